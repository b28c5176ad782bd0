"""C sources of TubeKinkNative.fmu and their generator (see README.md)."""
