# The simulator information |M| for gymnasium's Blackjack-v1 (toy_text), in the shape of the paper's F.3.
task_info: >-
  an expert Blackjack player and also an expert in python coding and Reinforcement Learning.
knowledge_type:
  policy: >-
    The policy in Blackjack is when to hit (take another card) and when to stick (stand), given your total,
    whether your hand is soft (an ace counting eleven) and the dealer's up card. For example, "Always stand on
    a hard 17 or more."
  dynamics: >-
    The dynamics describe how a hand goes on after your move: the card a hit brings, when your hand ends, and
    how the dealer plays once you stand. For example, "If you go over 21 you are bust and the hand is over."
  reward: >-
    The reward is what a finished hand is worth to you. For example, "If the dealer busts and you have not, you
    win one unit."
knowledge_function_example:
  policy: >-
    With a soft hand you cannot bust on the next card, so you can hit more boldly than with a hard one.
  dynamics: >-
    The dealer draws cards by a fixed rule once you stand, and a card counts its face value.
  reward: >-
    A win is worth +1, a push 0 and a loss -1.
knowledge_format:
  policy: "Policy function: observation -> action"
  dynamics: "Dynamics function: observation, action -> next_observation"
  reward: "Reward function: observation, action, next_observation -> reward"
observation_space_desc: >-
  The observation is your hand and the dealer's up card: player_sum, your best total (4 to 21 while you act,
  more once you are bust); usable_ace, true when an ace in your hand counts eleven (a soft hand); dealer_card,
  the dealer's face-up card from 1 (an ace) to 10 (a ten or a picture card). Two more fields say how the hand
  ended: dealer_total, the dealer's final total once she has played (0 before), and done. The deck is
  infinite: every card is drawn with replacement, ace to king equally likely; jack, queen and king count ten,
  an ace one or eleven.
action_space_desc: >-
  Two actions: 0 stick (stand: take no more cards, the dealer then plays and the hand is over) and 1 hit (take
  one more card).
hints:
  policy: >-
    The action must be 0 (stick) or 1 (hit).
  dynamics: >-
    For a hit, add one card to player_sum (an ace counts eleven where that keeps the total at 21 or under, and a
    soft hand's ace drops back to one when a card would take it over 21) and say whether the hand is over. For
    a stick, the hand is over: give the dealer's final total in dealer_total and done true. dealer_card never
    changes.
  reward: >-
    Based on the current state, the action and the resulting state, give what the hand is worth to you: 0 while
    the hand goes on, otherwise the result of the finished hand.
inference_format_example:
  policy: |-
    Expected output format: {"thought": "A hard 16 against a 10 ...", "action": 1}
  dynamics: |-
    Expected output format: {"thought": "I draw a 5: hard 21.", "next_state": {"player_sum": 21,
    "usable_ace": false, "dealer_card": 10, "dealer_total": 0, "done": false}, "terminal": false}
  reward: |-
    Expected output format: {"thought": "The hand goes on.", "reward": 0}
  agent: |-
    Expected output format: {"thought": "A soft 18 against a 9 ...", "action": 1}
# A hand wins one unit, loses one or pushes.
reward_range: [-1, 1]
scope_fields: >-
  "player_sum: [?]", "usable_ace: [?]", "dealer_card: [?]", where "?" is replaced with the preferred values or
  "any" if all values are suitable.
