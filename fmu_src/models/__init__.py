"""The models of the FMU family, one folder each (``fmu_src/models/<Name>/``): its
variable table, the generated ``config.h`` and ``model_variables.c``, its ``model.c``
behind the shared layers of ``fmu_src/native/`` and, where it has one, a generator hook;
``SPEC`` in its ``__init__.py`` is what the builders read (:mod:`..registry`)."""
