"""The imaginary data and its images under the game's symmetries (`introspect.augment_symmetries`).

Each trajectory's image under a symmetry (Domain.symmetries) is a trajectory of its own: every step's state,
action and next state transformed together, its reward, end and uncertainties (r_t, r_r) those of the step it
is the image of, its id the original's with "@<symmetry>" after it. So a table of N rows becomes N * (1 + the
number of symmetries), in the same trajectory order, and the stored dataset stays what was imagined.
"""

from __future__ import annotations

import json
from typing import Any

import pyarrow as pa

from uri_core.domain import Domain, Symmetry, require_symmetries


def augment_symmetries(table: pa.Table, domain: Domain) -> pa.Table:
    """`table` followed by its image under each of the domain's symmetries; raises where the game has none."""
    symmetries = require_symmetries(domain)
    return pa.concat_tables([table, *(_image(table, domain, s) for s in symmetries)])


def _image(table: pa.Table, domain: Domain, symmetry: Symmetry) -> pa.Table:
    states = [symmetry.state(json.loads(s)) for s in table.column("state_json").to_pylist()]
    next_states = [symmetry.state(json.loads(s)) for s in table.column("next_state_json").to_pylist()]
    columns: dict[str, Any] = {
        "trajectory_id": [f"{t}@{symmetry.name}" for t in table.column("trajectory_id").to_pylist()],
        "state_json": [json.dumps(s, sort_keys=True) for s in states],
        "state_vec": [domain.state_vector(s).tolist() for s in states],
        "action": [symmetry.action(int(a)) for a in table.column("action").to_pylist()],
        "next_state_json": [json.dumps(s, sort_keys=True) for s in next_states],
        "next_state_vec": [domain.state_vector(s).tolist() for s in next_states],
    }
    out = table
    for name, values in columns.items():
        at = out.schema.get_field_index(name)
        out = out.set_column(at, out.schema.field(at), pa.array(values, out.schema.field(at).type))
    return out
