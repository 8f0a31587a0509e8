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
  - Pace (GRF's own, measured in its matches): a step is 1.8 s of the match clock but players are slow against a zone, so most steps nobody changes zone. A player who is moving changes zone, one zone in his direction, on about 0.10 of the steps (one step in 10); the ball's carrier on about 0.10 of them; a loose ball on about 0.25 of them.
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
    Give only the key fields of the next observation (one step, 1.8 s of the clock, later); the game fills in the
    rest itself (every other player who has a direction changes zone at the pace below, the ball's owner stands
    in the ball's zone). Key fields:
    step, one more than now; score, a list of two integers [left, right]; ball_ownership, 1 for the Left team,
    2 for the Right team, 0 for no team or during a pass; ball_ownership_player, the owner's index (0-21) or -1;
    ball_zone, the ball's zone [x, y]; active_player_zone, the zone [x, y] of the player you control now. NOTE:
    if a player owns the ball, his zone and the ball zone must be the same. A player moves at most one zone per
    step, and at GRF's pace he changes zone on only about 0.10 of the steps (the ball's carrier on about
    0.10, a loose ball on about 0.25); on the other steps he stays in his zone. For instance, if the
    current observation shows the Left team player 3 in zone (12,4) and the chosen action is action_top, the
    next observation shows him in zone (12,5) on about 0.10 of the steps and in zone (12,4) on the others.
    A pass reaches its receiver, or the opponent who cuts it out, in the next step. After a goal, play restarts
    from the centre (zone (10, 6)) with a KickOff.
  reward: >-
    Based on the current texted observation and the action set, generate the dense reward of the current
    step's action and state, based on the reward code above. The rewards should be one of -2, -1, 0, 1, or 2.
  agent: >-
    You control the Left team's active player. Move towards the ball when you do not have it; with the ball,
    advance towards the right goal (x = 20) and shoot near the penalty area (x > 18, 4 < y < 8).
inference_format_example:
  policy: '{"thought": "give your thought to generate the action of the current step''s state, based on the policy code above.", "action": 5}'
  dynamics: '{"thought": "the ball and player 3 are in the zone [9,4], the active player controls the ball and goes top, the Right team has a very low chance to intercept, so the ball will be in the zone [9,5] in the next step.", "next_state": {"step": 2, "score": [0, 0], "ball_ownership": 1, "ball_ownership_player": 3, "ball_zone": [9, 5], "active_player_zone": [9, 5]}, "terminal": false}'
  reward: '{"thought": "give your thought to generate the dense reward of the current step''s action and state, based on the reward code above.", "reward": 1}'
  agent: '{"thought": "the ball is one zone to the east, so I run right.", "action": 5}'
# GRF's pace: the share of steps on which a player off the ball who has a direction, the ball's carrier and a
# loose ball change zone, measured once by benchmarks/grf_pace.py on development seeds (docs/football.md); the
# zone simulator moves at it (envs/football/post_process.py) and the text above states it.
pace:
  player: 0.10
  carrier: 0.10
  loose_ball: 0.25
# The reward hint's scale: one of -2, -1, 0, 1 or 2 (the simulated reward model clamps to it too).
reward_range: [-2, 2]
scope_fields: >-
  the game mode, which team owns the ball, the active player's role and zone (own half, midfield, final third,
  penalty area, wing or centre), the ball's zone and direction, the score and time, and how close the
  nearest opponents are
next_state_keys: >-
  only the key fields step, score, ball_ownership, ball_ownership_player, ball_zone and active_player_zone
code_vocabulary: |-
  obs is the observation as a record of the fields the text shows: obs.step, obs.score ([left, right]), obs.game_mode, obs.sticky_actions, obs.active_player (the index of the player you control), obs.ball_zone ([x, y]), obs.ball_direction, obs.ball_ownership (US 1, THEM 2, NOBODY 0), obs.ball_ownership_player (-1: nobody), and obs.player_0 ... obs.player_21, each with .team, .role, .zone and .direction; action is the action's index, nxt the next observation. Besides Python's own (len, abs, min, max, any, all) you may use: the actions by name (action_idle ... action_release_dribble), MOVES and PASSES; is_move(a), is_pass(a), is_shot(a); OPPONENT_GOAL [20, 6], OWN_GOAL [1, 6], CENTRE_SPOT [10, 6]; my_zone(obs), my_role(obs), facing(obs), ball_zone(obs), ball_owner(obs), zone_of(obs, i), role_of(obs, i); i_have_ball(obs), we_have_ball(obs), teammate_has_ball(obs), they_have_ball(obs), ball_is_loose(obs); sprinting(obs), dribbling(obs); for a zone z: in_own_half(z), in_opponent_half(z), in_own_box(z), in_opponent_box(z), near_own_box(z), near_opponent_box(z), on_wing(z), in_front_of_goal(z), distance_to_goal(z), distance_to_own_goal(z) (metres), angle_to_goal(z) (degrees); distance(a, b), direction_to(a, b); move_towards(obs, z), dribble_towards(obs, z) (the action that takes the player you control towards z); nearest_opponent(obs, z), nearest_teammate(obs, z), opponents_near(obs, z, zones), teammates_near(obs, z, zones), space_ahead(obs), teammate_in_direction(obs, i, direction), on_ball_path(obs); game_mode(obs), minute(obs), score_difference(obs); between two observations: scored(obs, nxt), conceded(obs, nxt), lost_ball(obs, nxt), won_ball(obs, nxt), gained_ground(obs, nxt); choice(items), avoid(actions). A policy rule returns the action to take; a dynamics rule returns what decides the step: pass_to(player), intercepted(chance), goal_chance(chance), loses_ball(chance), wins_ball(chance), restart(mode), kickoff_by('conceding' or 'scoring'); a reward rule returns the reward; a rule that does not apply returns nothing. Put a constant PRIORITY = n in a rule (1 first) where the text ranks it.
code_example:
  policy: |-
    def shoot_in_the_box(obs):
        # with the ball in the opponent's penalty area, shoot
        if i_have_ball(obs) and in_opponent_box(my_zone(obs)):
            return action_shot
  dynamics: |-
    def close_range_shot(obs, action, nxt):
        # a shot from inside the penalty area scores about one time in three
        if is_shot(action) and i_have_ball(obs) and in_opponent_box(my_zone(obs)):
            return goal_chance(0.3)
  reward: |-
    def reward_goal(obs, action, nxt):
        if scored(obs, nxt):
            return 2
