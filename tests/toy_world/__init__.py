"""A world written outside the package, the way a user adds one: a folder with a
:class:`~vd_env.worlds.World` subclass, and one line, ``register_world("fine_step",
"toy_world.world:FineStepWorld")``.  The tasks and the environments meet it only through the
World interface (``tests/test_worlds.py``)."""
