"""Prefect flows and the `uri` command line; thin wrappers over uri_core stages."""

from uri_core.offline import apply_offline_defaults

apply_offline_defaults()
