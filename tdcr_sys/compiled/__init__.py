"""The loop's C code from Python: build-on-first-use, struct mirrors, C blocks, the engine.

- :mod:`tdcr_sys.compiled.build`: compiles a C file of ``fmu/`` into a cached
  shared library and loads it (:func:`~tdcr_sys.compiled.build.shared_library`).
- :mod:`tdcr_sys.compiled.structs`: ctypes mirrors of the structs of
  ``fmu/blocks.h`` and ``fmu/model.h`` and their converters from the Python
  robot, parameters and trajectories.
- :mod:`tdcr_sys.compiled.blocks`: the C blocks of ``fmu/blocks.c`` as Python
  callables (:class:`~tdcr_sys.compiled.blocks.CBlocks`), for tests and use
  one block at a time.
- :mod:`tdcr_sys.compiled.rod`: the rod statics solver of :mod:`tdcr_sys.rod`
  in C (:class:`~tdcr_sys.compiled.rod.CompiledRodSolver`, ``fmu/rod.c``).
- :mod:`tdcr_sys.compiled.engine`: the whole loop in C
  (``simulate(..., engine="compiled")``).

Nothing is compiled or loaded on import.
"""
