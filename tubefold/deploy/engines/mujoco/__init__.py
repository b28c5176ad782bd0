"""The z-fold in MuJoCo (``docs/theory.md §14``)."""
