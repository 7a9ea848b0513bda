"""Independent implementations the tests hold the package to: the environment step in numpy
(:mod:`.numpy_step`), pymunk's substeps as a Python loop (:mod:`.pymunk_loop`)."""
