"""Deployment engines: what advances a z-fold in time (:mod:`.mujoco`: MuJoCo, with the
fold law in an engine plugin that hosts the FMU)."""
