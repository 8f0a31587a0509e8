"""Rehearsing (section 5.3): knowledge scopes, retrieval by scope, instantiation, imaginary rollouts."""
