"""Entry point of TubeKink.fmu: pythonfmu imports this module from the FMU's resources/.

pythonfmu compiles and runs this file again at every fmi2Instantiate, so it only
imports the slave class; the implementation is ``_tubekink_rt/slave.py`` (built from
``fmu_src/python/slave.py``).  The module name is unique to this FMU on purpose: two FMUs
whose entry scripts share a name, loaded in one process, would run the first one's code.
"""
if locals() is not globals():
    # pythonfmu 0.7.0's loader (findClass) runs this file with the module's dict as
    # globals and a fresh dict as locals, then releases the module dict although it
    # only borrowed it: one reference lost per fmi2Instantiate, until the dict is freed
    # under the module.  Give back the one reference it is about to drop.
    import ctypes

    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
    del ctypes

from _tubekink_rt.slave import TubeKink  # noqa: E402,F401
