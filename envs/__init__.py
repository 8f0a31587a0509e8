"""Games, each a uri Domain found through the `uri.domains` entry-point group."""

import uri_core  # noqa: F401  (importing uri_core sets the offline defaults first)
