"""The environments: one batched core (:mod:`.core`) behind the PettingZoo parallel env
(:mod:`.parallel`), the Gymnasium env and native vector env (:mod:`.gym`), and their
registration (:mod:`.registration`); :mod:`.view` keeps the rendering state of one copy;
:mod:`.workers` steps a vector env's copies in worker processes (for the physics world)."""
