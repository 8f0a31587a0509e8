"""uri: policy learning from tutorial books (Understanding, Rehearsing, Introspecting)."""

from uri_core.offline import apply_offline_defaults

apply_offline_defaults()

__version__ = "0.1.0"
