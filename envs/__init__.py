"""Games, each a uri Domain found through the `uri.domains` entry-point group."""

from uri_core.offline import apply_offline_defaults

apply_offline_defaults()
