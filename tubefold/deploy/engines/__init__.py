"""The engines that deploy a scene: :mod:`.planar` (the planar chain master)."""
