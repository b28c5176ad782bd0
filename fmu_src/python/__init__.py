"""TubeKink.fmu, the pythonfmu FMU: the slave (``slave.py``), its entry script
(``tubekink_slave.py``, copied into the FMU, never imported from here) and the build
(``build.py``: ``build_fmu(out_dir) -> Path``)."""
