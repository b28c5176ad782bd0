"""The engines that deploy a scene: :mod:`.planar` (the planar chain master) and
:mod:`.mujoco` (MuJoCo, the fold law in an engine plugin that hosts the FMU)."""
