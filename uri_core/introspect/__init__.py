"""Introspecting (paper section 5.4): uncertainty ensemble, CIQL, and the plain-torch policy."""

from uri_core.introspect.ciql import penalised_rewards, train_ciql, train_cql
from uri_core.introspect.ensemble import GaussianEnsemble, fit_ensemble, uncertainties
from uri_core.introspect.policy import PolicyNet, load_policy, save_policy

__all__ = ["GaussianEnsemble", "PolicyNet", "fit_ensemble", "load_policy", "penalised_rewards", "save_policy",
           "train_ciql", "train_cql", "uncertainties"]
