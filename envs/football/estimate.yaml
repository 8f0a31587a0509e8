# What the simulated provider's answers decide for football, for uri estimate (uri_core.estimate.Assumptions),
# per preset (`default` for any other). Measured by benchmarks/estimate_assumptions.py on the football
# paper-preset run of main (seed 0, 7,500 trajectories) and checked against its demo run (docs/estimate.md).
default:
  none_rate: 0.556
  pieces_per_segment:
    policy: 0.3704
    dynamics: 0.1111
    reward: 0.0617
  grouped_share: 0.0
  piece_tokens:
    policy: 78.6
    dynamics: 75.6
    reward: 62.0
  extract_tokens: 46.9  # measured again on a seed-1 tiny run of the merged code: extraction now answers only what the newest paragraph adds
  scope_tokens: 52.4
  reask_rate:
    extract: 0.0
    aggregate: 0.0
    scope: 0.0
    instantiate: 0.0
    policy: 0.0198
    dynamics: 0.0233
    reward: 0.0
    agent: 0.0
  thought_tokens:
    policy: 9.2
    dynamics: 12.4
    reward: 7.5
    agent: 0.0
    instantiate: 0.0
    aggregate: 40.0
  code_share: 0.739
  agent_sent_share: 1.0
  behaviour_sent_share: 1.0
