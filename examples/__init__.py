"""Short scripts over the library, each run by ``tests/test_examples.py``."""
