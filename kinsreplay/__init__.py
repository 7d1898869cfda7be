"""kins-replay: log-replay post-processing for the KINS integrated navigation system."""

__version__ = "0.1.0"
