# What the simulated provider's answers decide for Tic-Tac-Toe, for uri estimate (uri_core.estimate.Assumptions),
# per preset (`default` for any other). Measured by benchmarks/estimate_assumptions.py on a demo run
# of seed 1 (/tmp/ttt-demo-s1) and checked against the demo's own seed 0 (docs/estimate.md).
default:
  none_rate: 0.802
  pieces_per_segment:
    policy: 0.2778
    dynamics: 0.2037
    reward: 0.0556
  grouped_share: 0.0
  piece_tokens:
    policy: 112.1
    dynamics: 66.2
    reward: 143.3
  extract_tokens: 49.4
  scope_tokens: 58.8
  reask_rate:
    extract: 0.0
    aggregate: 0.0
    scope: 0.0
    instantiate: 0.0
    policy: 0.0208
    dynamics: 0.0562
    reward: 0.0
    agent: 0.0936
  thought_tokens:
    policy: 6.7
    dynamics: 15.8
    reward: 7.1
    agent: 14.8
    instantiate: 0.0
    aggregate: 40.0
  code_share: 0.861
  agent_sent_share: 0.1466
  behaviour_sent_share: 0.8218
# tiny: measured on a tiny run of main, seed 1 (/tmp/tiny-s1), checked on the tiny run of tests/test_pipeline.py (seed 0)
tiny:
  none_rate: 0.815
  pieces_per_segment:
    policy: 0.2222
    dynamics: 0.2222
    reward: 0.1111
  grouped_share: 0.0
  piece_tokens:
    policy: 166.0
    dynamics: 62.8
    reward: 194.0
  extract_tokens: 56.1
  scope_tokens: 78.4
  reask_rate:
    extract: 0.0
    aggregate: 0.0
    scope: 0.0
    instantiate: 0.0
    policy: 0.0
    dynamics: 0.3333
    reward: 0.0
    agent: 0.0204
  thought_tokens:
    policy: 5.7
    dynamics: 19.2
    reward: 7.0
    agent: 14.8
    instantiate: 0.0
    aggregate: 40.0
  code_share: 0.986
  agent_sent_share: 0.7123
  behaviour_sent_share: 0.7962
