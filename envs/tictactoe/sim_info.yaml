# The simulator information |M| for Tic-Tac-Toe (paper appendix F.3; scope fields from prompt 14).
task_info: >-
  an expert Tic-Tac-Toe player and also an expert in python coding and Reinforcement Learning.
knowledge_type:
  policy: >-
    The policy in Tic Tac Toe involves strategic placement of X's or O's on the game board to block the
    opponent's moves and create opportunities to complete a line. For example, "Always place your mark in the
    center if it is your first move, as it maximizes potential winning combinations."
  dynamics: >-
    This function describes the rules and changes in the game environment following player actions. For
    example, "If a player completes a row, column, or diagonal with the same symbol, they win the game.
    Otherwise, the game continues or ends in a draw if all spaces are filled without a winner."
  reward: >-
    This function outlines the incentives or penalties based on the game outcomes in Tic Tac Toe. For example,
    "Completing three consecutive symbols horizontally, vertically, or diagonally results in a win and positive
    reward, while failing to block an opponent's winning move results in a loss and a negative reward."
knowledge_function_example:
  policy: >-
    A common opening strategy is to place the first mark in the center of an empty board, which provides the
    most opportunities for setting up wins in subsequent moves. Another strategy involves placing the second
    mark in a corner if the center is already occupied by the opponent.
  dynamics: >-
    The board state changes with each player's move, leading to new potential lines for winning. A player wins
    by placing three of their marks in a horizontal, vertical, or diagonal row. If all nine squares are filled
    and no player has three in a row, the game is a draw.
  reward: >-
    You can classify the outcomes as follows: 2: Winning move; 1: Blocking an opponent's winning move;
    0: Neutral move; -1: Missing an opportunity to block an opponent's winning move; -2: Making a move that
    leads directly to a loss.
knowledge_format:
  policy: "Policy function: observation -> action"
  dynamics: "Dynamics function: observation, action -> next_observation"
  reward: "Reward function: observation, action, next_observation -> reward"
observation_space_desc: >-
  The observation space consists of a 3x3 grid representing the game board. Each cell can be empty or contain
  an 'X' or 'O' symbol. We use a 1x9 array with number 0, 1, and 2 to represent empty, 'X', and 'O'
  respectively. The board state is updated after each player's move, reflecting the current game
  configuration. We will use another line to tell you whose turn it is, 1 for X and 2 for O.
action_space_desc: >-
  The action space is discrete from 0 to 8, including 9 possible moves corresponding to the 9 cells on the
  game board. Players can place their mark ('X (1)' or 'O (2)') in any empty cell to make their move.
hints:
  policy: >-
    Cells are numbered 0 1 2 / 3 4 5 / 6 7 8 from the top-left. The action must be an empty cell.
  dynamics: >-
    The learner plays X and moves again in the next state: place X's mark at the action's cell, then, unless
    the game is over, imagine O's reply (one O mark in an empty cell) and give the board when it is X's turn
    again (player_turn 1). If a move ends the game (three in a line, or a full board), give the final board
    and terminal true. Earlier marks never change.
  agent: >-
    Cells are numbered 0 1 2 / 3 4 5 / 6 7 8 from the top-left; you play the mark whose turn it is, in an empty
    cell.
  reward: >-
    Based on current state, action, and resulting state, compute rewards as: +2 winning move; +1 blocking the
    opponent's winning move; 0 neutral move; -1 missing an opportunity to block; -2 a move leading to a loss.
inference_format_example:
  policy: |-
    For example, if it is X's turn and you observe the board state [1, 2, 0, 0, 0, 0, 0, 0, 0], the strategic
    thought might be "Placing X in the center (cell 4) could block O's potential diagonal completion and
    creates multiple opportunities for X to win on subsequent turns." Expected output format:
    {"thought": "Given the current board state [1,2,0,0,0,0,0,0,0] and that it's X's turn...", "action": 4}
  dynamics: |-
    Important keys in the observation: board, the board as a list of nine integers (0 for empty, 1 for X, 2 for
    O), for example [0,1,2,0,0,0,0,0,0]; player_turn, the current player (1 for X, 2 for O). Expected output
    format: {"thought": "Given the board [0,1,2,0,0,0,0,0,0] and the action to place X in the center, X's
    mark goes to cell 4 and O replies in cell 8.", "next_state": {"board": [0,1,2,0,1,0,0,0,2],
    "player_turn": 1}, "terminal": false}
  reward: |-
    Expected output format: {"thought": "Given the board state [0,1,2,0,0,0,0,0,0], the action to place X in the
    center, and the observed next state [0,1,2,0,1,0,0,0,2]. With X's placement resulting in no immediate win
    or loss and the game still in play, the reward for this action should be 0.", "reward": 0}
# The reward hint's scale: +2 a winning move ... -2 a move leading to a loss.
reward_range: [-2, 2]
scope_fields: >-
  "board: [(?), (?), (?), (?), (?), (?), (?), (?), (?)]", where "?" is replaced with the preferred values of
  each cell (0, 1, 2) or "any" if all values are suitable, and "player_turn: [?]" with the preferred player(s).
next_state_keys: >-
  board (the nine cells after the learner's mark and the opponent's reply) and player_turn (1 again, unless the
  game is over)
code_vocabulary: |-
  board is the list of nine cells (EMPTY 0, X 1, O 2) numbered 0 1 2 / 3 4 5 / 6 7 8 from the top-left, player the mark to move (1 or 2), action the cell it plays, next_board the board after the step. Besides Python's own (len, any, all, min, max, comprehensions) you may use: EMPTY, X, O; CENTRE (4), CORNERS [0, 2, 6, 8], EDGES [1, 3, 5, 7], LINES (the eight lines as triples of cells); opponent(mark); empty_cells(board); place(board, cell, mark) (a copy with the mark placed); has_line(board, mark); winning_cells(board, mark) (the empty cells that complete a line of mark); opposite(cell) (mirrored through the centre); choice(cells) (any one of them); avoid(cells) (they are never to be played). A policy rule returns the cell to play; a dynamics rule returns reply(cell), the opponent's answer, or game_over(winner) (winner None for a draw); a reward rule returns the reward; a rule that does not apply returns nothing. Put a constant PRIORITY = n in a rule (1 first) where the text ranks it.
code_example:
  policy: |-
    def take_centre(board, player):
        # the first move goes to the centre
        if len(empty_cells(board)) == 9:
            return CENTRE
  dynamics: |-
    def three_in_a_row_ends_the_game(board, player, action):
        if has_line(place(board, action, player), player):
            return game_over(player)
  reward: |-
    def reward_win(board, player, action, next_board):
        if action in winning_cells(board, player):
            return 2
