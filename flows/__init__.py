"""Prefect flows and the `uri` command line; thin wrappers over uri_core stages."""

import uri_core  # noqa: F401  (importing uri_core sets the offline defaults before prefect loads)
