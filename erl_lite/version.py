"""The package's version: part of every run's key in the run store (:func:`erl_lite.runs.config_hash`)."""
__version__ = "0.1.0"
