# The simulator information |M| for Google Research Football, from appendix F.4 of the paper.
# (The paper's F.4 lists the dynamics and reward function examples the wrong way round; they are
# put under the kind they describe here.)
task_info: "a football manager and also an expert in python coding and Reinforcement Learning."
knowledge_type:
  policy: >-
    The football manager policy is to give the tactics and strategies for all players in the team, such as
    how players should be used in the frontcourt during a match, or when forwards should take shots. For
    example: "When watching defenders you have to assess how they respond to their opponents as well as the ball."
  dynamics: >-
    Dynamics is to give the dynamics function or related rules of the football game under the football
    manager policy's action, such as after shooting, the ball will be in the goal or not. For example: "When
    the direction of shooting is vertical to the goal, the ball will be easy to the goal."
  reward: >-
    Reward is to give the reward or punishment of the football manager policy. For example: "When the
    forwards are restricted, the midfielder can support and take away the defenders, which is a very
    encouraging behavior."
knowledge_format:
  policy: "Policy function: observation -> action"
  dynamics: "Dynamics function: observation, action -> next_observation"
  reward: "Reward function: observation, action, next_observation -> reward"
knowledge_function_example:
  policy: >-
    "4-4-2 is a good formation for a team with a strong midfield, because it allows the team to control the
    ball and keep possession. To play this formation, the team should have two central midfielders, two
    wingers, and two strikers. The central midfielders should be able to pass the ball well and control the
    game. The wingers should be able to run up and down the wing, and cross the ball into the box. The
    strikers should be able to score goals"
  dynamics: >-
    "When the direction of shooting is vertical to the goal, the ball will be easy to the goal."
  reward: >-
    "The behavior that is encouraged is when the forwards are restricted, the midfielder can support and take
    away the defenders. This is a very encouraging behavior because it allows the team to keep possession of
    the ball and control the game. You should only identify 5 types of rewards: 2: Optimal behavior; 1:
    Encouraging behavior; 0: Borderline behavior; -1: Punishing behavior; -2: Worst behavior."
observation_space_desc: |-
  First, it provides information such as the time and score of the match. Second, which side has control of the ball, and the active player in the Left team you need to propose corresponding policies to him.
  Next is the position, direction and role information of each player:
  - In this text description, the football grass field, which is 120m * 90m in the real world, is divided into 240 zones in the simulator, where "x" ranges from 1 to 20 (left to right from the left team's perspective) and "y" ranges from 1 to 12 (bottom to top).
  - Based on this transformation, the concepts in real-world football field can be mapped to the simulator. For instance: the center circle is at (10, 6), and the lower left corner from the left team's view is at (1, 1), and the upper right corner position of the Right team is (20, 12); the distance from (10, 5) to (11, 5) in the real world is 12m, and the distance from (10, 5) to (10, 6) is 7.5m; the left team's penalty area is zone (1, 4)-(1, 8)-(2, 8)-(2, 4), and the right team's penalty area is zone (20, 4)-(20, 8)-(18, 8)-(18, 4); the center circle position of the field is zone (10, 6), where the game starts.
  - The position of the player is defined by the player's moving in the corresponding direction, including north, northeast, east, southeast, south, southwest, west, northwest (or none when he stands still).
  - Role information: for each team, player roles are fixed: Goalkeeper, Defender, Midfielder or Forward. Players 0-10 are the Left team, 11-21 the Right team.
  - ball_ownership: 1 for the Left team, 2 for the Right team, 0 for no team or during a pass; ball_ownership_player is the owner's index or -1.
  NOTE: Venues never interchange or change. Following the position information is direction, meaning the direction the player is currently facing and the direction of future actions.
action_space_desc: |-
  The action set includes (the number is the action's index):
  0. action_idle: A no-op action, sticky actions are not affected (player maintains his directional movement etc.)
  1. action_left: Sticky action and will change the player's direction, player will continue to move left until another action is taken. Such as, from zone(11,4) to zone(10,4)
  2. action_top_left: Sticky action, from zone(11,4) to zone(10,5)
  3. action_top: Sticky action, from zone(11,4) to zone(11,5)
  4. action_top_right: Sticky action, from zone(11,4) to zone(12,5)
  5. action_right: Sticky action, from zone(11,4) to zone(12,4)
  6. action_bottom_right: Sticky action, from zone(11,4) to zone(12,3)
  7. action_bottom: Sticky action, from zone(11,4) to zone(11,3)
  8. action_bottom_left: Sticky action, from zone(11,4) to zone(10,3)
  9. action_long_pass: The player will long pass to their teammate in his current direction. Before you pass, you should release the sprint if the agent is doing sprint. A long pass covers a large distance on the field
  10. action_high_pass: The player will high pass to their teammate in his current direction. A high pass sends the ball into the air, often over obstacles, to reach a teammate
  11. action_short_pass: The player will short pass to their teammate in his current direction. Before you pass, make sure the direction is fine, using actions 1-8 to change the direction. A short pass is a quick and close-range exchange between teammates, commonly used to maintain possession and build an attack
  12. action_shot: Players will try to shoot. When near to the opponent penalty area, such as zone (x, y), x > 18, 4 < y < 8, try to shoot
  13. action_sprint: the agent will sprint in the sticky action's direction, it will make the agent run faster
  14. action_release_direction: Player will stop moving in the current direction
  15. action_release_sprint: Player will stop sprinting, only when the agent is sprinting
  16. action_sliding: The player will try to slide tackle. If your position is on the opponent's path with the ball, you can intercept it. However, if the sliding tackle fails, you will be separated by a large distance
  17. action_dribble: Players will try to dribble. When they have the ball, dribbling will greatly improve the success rate of dribbling, especially in multi-person double-teams
  18. action_release_dribble: Player will stop dribbling
hints:
  policy: >-
    For example, if the active player is Player 2 and you want him to close to the ball and control it, in the
    texted observation: Forward Player 2 is at Zone(9,9); the ball is at Zone(11,8). Your thought should be:
    "Given these coordinates, the ball is diagonally one zone to the right (east) and one zone down (south)
    from the player's current position. The most direct route to the ball would indeed be diagonally towards
    the bottom right. Therefore, the most appropriate action for Forward Player 2 in this situation would be:
    action_bottom_right"
  dynamics: >-
    Important keys in the observation: score, the current score of the match, a list of two integers such as
    [0,0]; step, the current step of the match (one more in the next state); ball_ownership, 1 for left team,
    2 for right team, 0 for no team/during passing; the active player's zone [x,y]; ball_zone, the ball
    position [x,y]. NOTE: if a player owns the ball, his zone and the ball zone must be the same. A player
    moves at most one zone per step. For instance, if the current observation shows the Left team player 3 in
    zone (12,4) and the chosen action is "Top," the next observation should show the player in zone (12,5).
    After a goal, play restarts from the centre (zone (10, 6)) with a KickOff.
  reward: >-
    Based on the current texted observation and the action set, generate the dense reward of the current
    step's action and state, based on the reward code above. The rewards should be one of -2, -1, 0, 1, or 2.
  agent: >-
    You control the Left team's active player. Move towards the ball when you do not have it; with the ball,
    advance towards the right goal (x = 20) and shoot near the penalty area (x > 18, 4 < y < 8).
inference_format_example:
  policy: '{"thought": "give your thought to generate the action of the current step''s state, based on the policy code above.", "action": 5}'
  dynamics: '{"thought": "the ball and player 3 are in the zone [9,4], the active player controls the ball and goes top, the Right team has a very low chance to intercept, so the ball will be in the zone [9,5] in the next step.", "next_state": {"...": "every key of state_json, updated"}, "terminal": false}'
  reward: '{"thought": "give your thought to generate the dense reward of the current step''s action and state, based on the reward code above.", "reward": 1}'
  agent: '{"thought": "the ball is one zone to the east, so I run right.", "action": 5}'
# The reward hint's scale: one of -2, -1, 0, 1 or 2 (the simulated reward model clamps to it too).
reward_range: [-2, 2]
scope_fields: >-
  the game mode, which team owns the ball, the active player's role and zone (own half, midfield, final third,
  penalty area, wing or centre), the ball's zone and direction, the score and time, and how close the
  nearest opponents are
