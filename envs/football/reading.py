"""How the simulator reads football English: the game's words, and clauses of them as pseudocode.

The lexicon is general football English (the actions, set pieces, possession, places on the pitch, pressure,
roles, score and time, and English words of likelihood and worth), never a book's phrases. The grammar reads a
clause as one of three things, and writes pseudocode over envs/football/primitives.py:

- an instruction (an imperative, "should", or a player in the present tense: "defenders retreat") gives
  policy rules `def rule(obs)`: under the clause's conditions, the action each verb names
  (`return action_shot`, `return move_towards(obs, OWN_GOAL)`), or `avoid(action)` where it is negated or
  set aside ("never", "do not", "rather than"). To dribble is to run with the ball under close control, towards
  the opponent's goal: `dribble_towards(obs, OPPONENT_GOAL)`. A verb carries what it needs: one that plays the
  ball needs the ball (`i_have_ball(obs)`), one that goes for it needs the ball not ours; at a set piece the
  taker needs only that it is not the opponents' ball.
- a statement of worth ("... is the worst outcome", "is encouraging") gives a reward rule
  `def rule(obs, action, nxt)` returning -2..2 where the event it names happened.
- a statement of fact about passes, shots, tackles and restarts gives a dynamics rule
  `def rule(obs, action, nxt)` returning what the imagined step should do: `pass_to(player)`,
  `intercepted(chance)`, `goal_chance(chance)`, `loses_ball(chance)`, `wins_ball(chance)`,
  `restart(mode)`, `kickoff_by(team)`. `nxt` is the step imagined so far (after a pass, the ball is at
  the receiver). Likelihood words give the chances: "always" 1, "very likely" 0.9, "likely", "usually",
  "a real chance" 0.6, "can", "may", "might" 0.3, "rarely", "hard" 0.1, "almost never" 0.05, "never" 0; a
  comparison with no base ("more likely") is not read. "X falls with distance / the angle" is read as
  `falls_with(x, scale)` (one half at 20 m, at 45 degrees) times an even chance.

Conditions are the clause's `if` / `when` parts, a leading "In his own half, ...", and place, pressure and
possession words standing beside a verb ("dribble in the opponent's half"); "into", "to" and "towards" name a
destination, not a condition. A set piece named earlier in a paragraph is the condition of the instructions
that follow it there; whose ball it named ("Sprinting with the ball is ...") is the condition of those whose
verbs need no ball of their own ("stop sprinting when a defender is close"). A clause whose condition holds no word the grammar knows is not read.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field

from uri_core.sim.reader import Clause, Statement, Token

_NUMBERS = {5: "five", 10: "ten", 11: "eleven", 12: "twelve", 15: "fifteen", 16: "sixteen", 18: "eighteen",
            20: "twenty", 25: "twenty-five", 30: "thirty", 35: "thirty-five", 40: "forty"}


def _distances() -> list[tuple[str, str]]:
    """Distances to goal in metres (or yards): "ten metres or less", "within 20 m", "more than thirty metres"."""
    out = []
    unit = r"(?:metres|meters|m|yards)"
    for n, word in _NUMBERS.items():
        num = rf"(?:{n}|{word})"
        out.append((rf"(?:within|less than|under|inside|no more than|at most) {num} {unit}|{num} {unit} or (?:less|closer"
                    rf"|nearer|fewer)", f"DIST_LE:{n}"))
        out.append((rf"(?:more than|over|beyond|at least|further than|farther than) {num} {unit}", f"DIST_GT:{n}"))
    return out


_OWNER = r"(?:the |a |an |your |his |her |their |our |its |one's )?"
_OPP = r"(?:opponent's|opponents'|opposition's|opposing|other team's|rival's|rivals'|opposition)"
_BOX = r"(?:penalty area|penalty box|box|eighteen-yard box|18-yard box|area)"

LEXICON: tuple[tuple[str, str], ...] = (
    # ---------------------------------------------------------------- words that end a reading
    (r"even (?:when|if|though)|although|though", "CONCESSIVE"),
    (r"(?:from|in|at) there|in that case|this|that way|such a (?:move|pass|shot|run)", "ANAPHORA"),
    (r"more (?:likely|often|time|chance|dangerous|space)|less (?:likely|often)|(?:far |much )?more often"
     r"|than (?:a|an|the|any)", "COMPARATIVE"),
    # ---------------------------------------------------------------- set pieces
    (r"corner flags?", "CORNER_FLAG"),
    (r"(?:a |the )?set[- ]pieces?|(?:a |the )?dead[- ]ball situations?|(?:a |the )?restarts? of play", "SET_PIECE"),
    (r"(?:a |the )?corner(?: kick)?s?", "MODE:Corner"),
    (r"(?:a |the )?free[- ]kicks?", "MODE:FreeKick"),
    (r"(?:a |the )?penalty kicks?|(?:a |the )?penalt(?:y|ies)(?! area| box| spot)|(?:a |the )?spot[- ]kicks?",
     "MODE:Penalty"),
    (r"(?:a |the )?throw[- ]ins?", "MODE:ThrowIn"),
    (r"(?:a |the )?goal[- ]kicks?", "MODE:GoalKick"),
    (r"(?:a |the )?kick[- ]?offs?", "MODE:KickOff"),
    (r"penalty spot", "PENALTY_SPOT"),
    # ---------------------------------------------------------------- places
    (rf"{_OWNER}own half|our half|the defensive half|in (?:your|his|our|its|their) own(?= *$| *,)", "PLACE:own_half"),
    (rf"{_OWNER}{_OPP} half|their half|the attacking half|the other half|the final third", "PLACE:opp_half"),
    (rf"{_OWNER}own {_BOX}|our {_BOX}", "PLACE:own_box"),
    (rf"(?:the )?(?:edge|fringe|top) of (?:the )?(?:{_OPP} )?{_BOX}", "PLACE:box_edge"),
    (rf"(?:near|close to|around|outside|just outside) {_OWNER}own (?:{_BOX}|goal)|near (?:your|our|his) own (?:{_BOX}|goal)",
     "PLACE:near_own_box"),
    (rf"(?:near|close to|around|approaching) (?:the )?(?:{_OPP} )?(?:{_BOX}|goal)", "PLACE:near_box"),
    (rf"(?:outside|from outside) (?:the )?(?:{_OPP} )?{_BOX}|long[- ]range|from (?:long )?distance|from far out"
     rf"|from range", "PLACE:outside_box"),
    (rf"(?:the )?(?:centre|center|middle) of (?:the )?{_BOX}|in front of (?:the )?goal|between the posts", "PLACE:front_goal"),
    (rf"(?:the )?{_OPP} {_BOX}|(?:the |a )?{_BOX}|inside the {_BOX}", "PLACE:opp_box"),
    (r"(?:within|in|inside) shooting range|(?:within|in) range(?: of (?:the )?goal)?|close to (?:the )?goal"
     r"|near (?:the )?goal|close in", "PLACE:range"),
    (r"far (?:from|away from|out from) (?:the )?goal|a long way from (?:the )?goal|deep in (?:your|our|his) own half",
     "PLACE:far"),
    (r"(?:the )?(?:wings?|flanks?)|wide|out wide|(?:the )?touchlines?|(?:a )?tight angle", "PLACE:wing"),
    *_distances(),
    # ---------------------------------------------------------------- pressure and space
    (r"two (?:defenders|opponents|players|men|markers|rivals) (?:are |is )?(?:clos(?:e|es|ing) in|close|near|around"
     r"|on (?:him|you|the ball))"
     r"|double[- ]team(?:s|ed|ing)?|(?:two|several|many) (?:defenders|opponents) at (?:the same|one) time", "PRESSED2"),
    (r"(?:an? |the )?(?:opponents?|defenders?|markers?|rivals?|opposing players?|m[ae]n) (?:clos(?:e|es|ing) in|closes? down"
     r"|(?:is |are |gets? |comes? )?(?:close|near|nearby|tight|on (?:him|you|the ball|top of him))|presses|press)"
     r"|under pressure|(?:is |are |when )?(?:pressed|pressured|closely marked|tightly marked|marked)|closes? in", "PRESSED"),
    (r"(?:nobody|no one|no opponent|no defender|no-one) (?:is )?(?:near|close|around|nearby)|unmarked|unpressed"
     r"|with time on the ball|(?:is )?free(?! kick| teammate| defender| man| player)", "FREE"),
    (r"(?:the )?way forward is (?:closed|blocked)|no space|(?:there is )?no room", "CLOSED"),
    (r"(?:open |empty |free )?space (?:in front|ahead)(?: of (?:him|you|the player))?|(?:there is )?(?:open |empty )space"
     r"|space to run into|room to run|(?:open |empty )?space", "SPACE"),
    (r"(?:on|in) the path of|in the way of|in the line of", "ON_PATH"),
    # ---------------------------------------------------------------- possession
    (r"keep(?:s|ing)? (?:the ball|possession)|hold(?:s|ing)? on to the ball", "KEEP"),
    (r"counter-attack(?:s|ing)?|(?:are |is )?on the break|break(?:s)? forward", "COUNTER"),
    (r"(?:has|have|having|owns|own|gets|get|receives|receive) the ball|(?:is |are )?in possession(?: of the ball)?"
     r"|on the ball|with the ball|has it|(?:the )?ball carrier|the player in possession|the man on the ball",
     "BALL_HELD"),
    (r"without the ball|off the ball|out of possession|(?:do|does) not have the ball", "NO_BALL"),
    (r"(?:the )?ball is loose|(?:a |the )?loose balls?|loose|(?:the )?second balls?|(?:a )?fifty-fifty(?: ball)?"
     r"|(?:nobody|no one|no-one|neither team) (?:has|owns|controls) (?:it|the ball)", "LOOSE"),
    (r"los(?:e|es|ing) (?:the ball|possession)|lost (?:the ball|possession)|(?:a )?lost ball|giv(?:e|es|ing) "
     r"(?:the ball|it) (?:away|back to the opponents?|to the opponents?)|gave (?:the ball|it) away|turnovers?",
     "BALL_LOST"),
    (r"(?:win|wins|won|winning|regain|regains|regaining|recover|recovers|recovering) (?:the ball|possession|it)(?: back)?"
     r"|(?:the )?ball is won", "BALL_WON"),
    (r"tak(?:e|es|ing) the ball|steal(?:s|ing)? the ball|dispossess(?:es|ing)?|rob(?:s|bing)? (?:him|the ball)",
     "TAKE_BALL"),
    # ---------------------------------------------------------------- events and outcomes
    (r"(?:the )?chances? of (?:scoring|a goal)|(?:the )?scoring chance", "GOAL_CHANCE"),
    (r"conced(?:e|es|ed|ing)(?: a goal)?|(?:a )?goals? against(?: you| us| them)?|let(?:s|ting)? in a goal", "GOAL_AGAINST"),
    (r"scor(?:e|es|ed|ing)(?: a goal| goals)?|goes in|go in|finds? the net|(?:a |the )?goal (?:is |was )?scored"
     r"|after a goal|(?:a )?goals? for (?:your|our|the|his) (?:team|side)|(?:a )?goals? for (?:you|us)", "GOAL_FOR"),
    (r"restarts?|resumes?|starts? again|begins? again", "RESTART"),
    (r"(?:the )?(?:team|side) that conceded|(?:the )?conceding (?:team|side)|(?:the )?team that let (?:it|the goal) in",
     "CONCEDING_TEAM"),
    (r"intercept(?:s|ed|ing|ion)?|cut(?:s|ting)? (?:the pass |the ball |it )?out|picks? off|read the pass", "INTERCEPT"),
    (r"sav(?:e|es|ed|ing)|stops? the shot|keeps? it out", "SAVE"),
    (r"(?:nearly|almost|virtually) (?:everything|all|every (?:shot|pass|one))", "QUANT:0.95"),
    (r"everything|every (?:shot|pass|time)", "QUANT:1.0"),
    (r"falls? with|drops? with|decreases? with|shrinks? with|declines? with|gets? (?:smaller|lower) with", "FALLS"),
    (r"(?:the )?distance", "DISTANCE"),
    (r"(?:the )?angle", "ANGLE"),
    (r"(?:the )?teammate (?:nearest|closest to) (?:that|this|the|his) direction|(?:the )?(?:nearest|closest) teammate in"
     r" (?:that|the|his) direction|(?:the )?teammate (?:he is )?facing|in the direction (?:the passer|he|the player)"
     r" (?:faces|is facing)", "FACING_TEAMMATE"),
    (r"goes to|go to|reaches|arrives at|finds|travels to|lands with", "GOES_TO"),
    (r"(?:towards|into|through|among|near|past) (?:many|several|lots of|a crowd of|a group of|a number of) "
     r"(?:opponents|defenders|players|rivals)|into traffic|into a crowd", "MANY_OPPONENTS"),
    (r"within (?:a|one) zone of the receiver|(?:near|close to|around|next to) the receiver", "NEAR_RECEIVER"),
    # ---------------------------------------------------------------- likelihood and worth
    (r"very likely|almost always|nearly always|almost certainly|almost sure to", "CHANCE:0.9"),
    (r"(?:is |are )?likely|probably|usually|often|tends? to|a (?:good|real|decent) chance|a big chance", "CHANCE:0.6"),
    (r"sometimes|occasionally|a (?:small )?chance|now and then", "CHANCE:0.3"),
    (r"rarely|seldom|(?:is |are )?unlikely|hardly ever|little chance|(?:much |far |a lot )?harder|(?:very )?hard",
     "CHANCE:0.1"),
    (r"almost never|nearly never|virtually never|hardly ever", "CHANCE:0.05"),
    (r"(?:is |are |would be )?(?:the )?best (?:thing|outcome|behaviou?r|result)|(?:is |are )?optimal(?: behaviou?r)?"
     r"|(?:a |the )?(?:reward|score|value) of \+?2|worth \+?2|\+2", "VALUE:2"),
    (r"(?:is |are )?(?:very |highly |most )?encouraging(?: behaviou?r)?|(?:is |are )?(?:good|real) progress"
     r"|(?:is |are )?rewarded|(?:a )?good (?:thing|behaviou?r)|(?:a |the )?(?:reward|score|value) of \+?1|worth \+?1|\+1",
     "VALUE:1"),
    (r"(?:is |are )?borderline(?: behaviou?r)?|(?:is |are )?neutral(?: behaviou?r)?|(?:a )?(?:reward|value) of 0|worth 0",
     "VALUE:0"),
    (r"(?:is |are )?(?:very )?(?:costly|punishing|punished)(?: behaviou?r)?|(?:a )?bad (?:thing|behaviou?r)"
     r"|(?:a |the )?(?:reward|score|value) of -1|worth -1|-1", "VALUE:-1"),
    (r"(?:is |are |would be )?(?:the )?worst(?: (?:thing|outcome|behaviou?r|result|mistake))?"
     r"|(?:a |the )?(?:reward|score|value) of -2|worth -2|-2", "VALUE:-2"),
    # ---------------------------------------------------------------- score and time
    (r"(?:(?:your|our|the|his|their) (?:team|side) |you |we )?(?:leads?|is leading|are leading|is ahead|are ahead"
     r"|is winning|are winning)(?! (?:the|to|straight|directly|into))|in the lead", "LEADS"),
    (r"(?:(?:your|our|the|his|their) (?:team|side) |you |we )?(?:trails?|is trailing|are trailing|is behind|are behind"
     r"|falls? behind|is losing|are losing)(?! the ball| possession)", "TRAILS"),
    (r"(?:the )?scores? (?:is |are )?level|level|drawing|tied", "LEVEL"),
    (r"late in (?:the|a) (?:match|game|half)|late on|in the (?:last|final|closing) (?:minutes|stages|ten minutes"
     r"|quarter of an hour)|near the end(?: of the (?:match|game))?|the closing minutes|late", "LATE"),
    (r"early in (?:the|a) (?:match|game)|in the (?:first|opening) (?:minutes|stages)", "EARLY"),
    # ---------------------------------------------------------------- who
    (rf"(?:the )?{_OPP} (?:centre forward|center forward|forwards?|strikers?|wingers?|defenders?|midfielders?|goalkeeper"
     rf"|keeper|attackers?|players?|team)|(?:the )?opponents?|(?:the )?opposition|(?:the )?other team|(?:the )?rivals?"
     rf"|(?:his|their) (?:man|forward|striker|winger|marker)|the attackers?|an attacker", "OPP"),
    (r"(?:a |the |his |your |their )?(?:team-?mates?|colleagues?|partners?|free man|spare man|the free player)", "TEAMMATE"),
    (r"(?:your|our|his|the|their) (?:team|side)|(?:the )?team|we|us", "TEAM"),
    (r"(?:the |a )?(?:goalkeepers?|keepers?|goalies?)", "ROLE:Goalkeeper"),
    (r"(?:the |a )?(?:centre[- ]backs?|center[- ]backs?|full[- ]backs?|(?:left|right)[- ]backs?|cent(?:re|er)[- ]hal(?:f|ves)"
     r"|defenders?|the back (?:four|line|three)|defensive line)", "ROLE:Defender"),
    (r"(?:the |a )?(?:wingers?|wide (?:midfielders?|players?|forwards?|men|man))", "ROLE:Wide"),
    (r"(?:the |a )?(?:central |defensive |attacking |holding |centre |center )?midfielders?|(?:the )?midfield", "ROLE:Midfielder"),
    (r"(?:the |a |our |your |his |their |two |three )(?:centre |center )?forwards?|forwards|(?:the |a )?strikers?"
     r"|(?:the )?cent(?:re|er) forward", "ROLE:Forward"),
    (r"(?:the )?nearest players?|(?:the )?players? near(?:est)? (?:to )?the ball|(?:the |a )?players?|(?:the )?taker"
     r"|(?:the )?passer", "PLAYERS"),
    (r"he|him|himself|you|your|yourself", "SELF"),
    (r"(?:the )?ball", "BALL"),
    # ---------------------------------------------------------------- actions
    (r"slide tackles?|sliding tackles?|slid(?:e|es|ing)(?: in)?|dive in|dives in|diving in|go(?:es)? to ground", "SLIDE"),
    (r"shots?(?: on target)?|(?:strik(?:e|es|ing)|struck) (?:the ball|at goal)|(?:have|take|try) a shot"
     r"|shot directly"
     r"|fire at goal", "SHOOT"),
    (r"short pass(?:es)?|pass(?:es)? short|(?:kept|keep it|play it|played|keep the restart) short|short balls?",
     "SHORT_PASS"),
    (r"long pass(?:es)?|long balls?|play(?:ed)? (?:it |the ball )?long|hit (?:it )?long|go long|switch(?:es|ing)? (?:the )?play",
     "LONG_PASS"),
    (r"high pass(?:es)?|cross(?:es|ed|ing)?(?: the ball)?|lift(?:s|ing)? the ball|chip(?:s|ping)?(?: the ball)?"
     r"|lob(?:s|bing)?", "HIGH_PASS"),
    (r"clear(?:s|ed|ing)?(?: the ball| it| his lines)?|clearances?|boot(?:s)? it|hoof(?:s)? it", "CLEAR"),
    (r"pass(?:es|ed|ing)?|lay(?:s)? (?:it |the ball )?off|distribut(?:e|es|ing) (?:it|the ball)|play(?:s)? (?:it|the ball)"
     r" (?:to|back|backwards|sideways)|give(?:s)? (?:it|the ball) to|find(?:s)? (?:a|the) (?:teammate|free man)", "PASS"),
    (r"the dribble|take (?:him|them|the man|his man|people|players|defenders|opponents|his marker|your man) on"
     r"|keep(?:s|ing)? (?:it|the ball) (?:close|tight) to (?:your|his) feet|beat(?:s|ing)? (?:the|a|his) (?:man|defender|opponent)"
     r"|keep(?:s|ing)? the ball close", "DRIBBLE"),
    (r"release(?:s)? the sprint|stop(?:s)? sprinting|stop running fast|slow(?:s)? down|come off the sprint"
     r"|ease off the sprint", "RELEASE_SPRINT"),
    (r"at full speed|burst(?:s)? forward", "SPRINT"),
    (r"cut(?:s|ting)? inside|cut(?:s|ting)? in|com(?:e|es|ing) inside|mov(?:e|es|ing) inside|drift(?:s|ing)? inside"
     r"|moving diagonally towards the centre", "CUT_INSIDE"),
    (r"run(?:s|ning)? at (?:goal|the defence|the defense|the defenders)|run(?:s|ning)? towards goal|driv(?:e|es|ing) at goal"
     r"|carr(?:y|ies|ying) (?:the ball|it)(?: forward)?|run(?:s|ning)? with the ball|head(?:s|ing)? for goal|attack(?:s|ing)? the goal"
     r"|go(?:es)? forward|play(?:s)? forward"
     r"|go(?:es|ing)? (?:straight )?at (?:goal|the goal|the defence|their defence|the defenders|their back line)", "RUN_GOAL"),
    (r"counter-press(?:es|ing)?|press(?:es|ing)?(?: high)?|clos(?:e|es|ing) down|chas(?:e|es|ing)|go(?:es)? to the ball|go(?:es)? (?:to|after) it(?= *$| *,)"
     r"|go(?:es)? for the ball|hunt(?:s|ing)? (?:the ball|him)|attack(?:s)? the ball", "PRESS"),
    (r"support(?:s|ing)?(?: the player| the attack)?|mov(?:e|es) up in support|in support|run(?:s)? into space"
     r"|make(?:s)? (?:a run|runs)|overlap(?:s|ping)?|offer(?:s)? (?:a pass|an option)|give(?:s)? width", "SUPPORT"),
    (r"push(?:es)? up|mov(?:e|es) up|push(?:es)? (?:more )?(?:players )?forward|step(?:s)? up|get(?:s)? forward",
     "ADVANCE"),
    (r"drop(?:s)? back|fall(?:s)? back|track(?:s)? back|get(?:s)? back|com(?:e|es) back", "RETREAT"),
    (r"stay(?:s)? goal-side|keep(?:s)? goal-side|goal-side|(?:stay(?:s)? |keep(?:s)? )?on the goal side(?: of (?:your|his|the) man)?|stay(?:s)? between (?:the|his) (?:attacker|man|ball) and"
     r" (?:the|his|your) (?:own )?goal", "GOAL_SIDE"),
    (r"mark(?:s|ing)?(?: tightly| closely)?|stay(?:s)? close to|track(?:s)? (?:his|the) (?:man|runner)", "MARK"),
    (r"stand(?:s)? still|stay(?:s)? in position|hold(?:s)? (?:your|his) position|wait(?:s)?", "STAND"),
    (r"high", "MOD:high"),
    (r"long", "MOD:long"),
    (r"short", "MOD:short"),
    (r"(?:your|his|our|their|its) own (?:goal|end)|our goal|backwards?", "OWN_END"),
    (r"into|towards|toward|onto|over|away from|to", "TO"),
)

# the code of each action concept
ACTION = {
    "SHOOT": "action_shot", "PASS": "action_short_pass", "SHORT_PASS": "action_short_pass",
    "LONG_PASS": "action_long_pass", "HIGH_PASS": "action_high_pass", "CLEAR": "action_long_pass",
    "DRIBBLE": "dribble_towards(obs, OPPONENT_GOAL)", "SPRINT": "action_sprint", "RELEASE_SPRINT": "action_release_sprint",
    "SLIDE": "action_sliding", "STAND": "action_idle",
    "RUN_GOAL": "move_towards(obs, OPPONENT_GOAL)",
    "CUT_INSIDE": "move_towards(obs, [my_zone(obs)[0] + 1, 6])",
    "PRESS": "move_towards(obs, ball_zone(obs))",
    "SUPPORT": "move_towards(obs, [ball_zone(obs)[0] + 2, my_zone(obs)[1]])",
    "ADVANCE": "move_towards(obs, [my_zone(obs)[0] + 1, my_zone(obs)[1]])",
    "RETREAT": "move_towards(obs, OWN_GOAL)",
    "CARRY_BACK": "move_towards(obs, OWN_GOAL)",
    "GOAL_SIDE": "move_towards(obs, [ball_zone(obs)[0] - 1, ball_zone(obs)[1]])",
    "MARK": "move_towards(obs, zone_of(obs, nearest_opponent(obs)))",
}
_ON_BALL = {"SHOOT", "PASS", "SHORT_PASS", "LONG_PASS", "HIGH_PASS", "CLEAR", "DRIBBLE", "RUN_GOAL", "CUT_INSIDE",
            "CARRY_BACK"}
_OFF_BALL = {"PRESS", "SLIDE", "MARK", "GOAL_SIDE", "RETREAT"}
_MODIFIED = {"CLEAR": {"MOD:high": "HIGH_PASS"}, "PASS": {"MOD:high": "HIGH_PASS", "MOD:long": "LONG_PASS",
                                                           "MOD:short": "SHORT_PASS"}}
_ROLES = {"ROLE:Goalkeeper": "my_role(obs) == 'Goalkeeper'", "ROLE:Defender": "my_role(obs) == 'Defender'",
          "ROLE:Midfielder": "my_role(obs) == 'Midfielder'", "ROLE:Forward": "my_role(obs) == 'Forward'",
          "ROLE:Wide": "my_role(obs) in ('Midfielder', 'Forward')"}
_PLACES = {"own_half": "in_own_half({z})", "opp_half": "in_opponent_half({z})", "own_box": "in_own_box({z})",
           "opp_box": "in_opponent_box({z})", "near_box": "near_opponent_box({z})", "near_own_box": "near_own_box({z})",
           "box_edge": "near_opponent_box({z}) and not in_opponent_box({z})", "outside_box": "not in_opponent_box({z})",
           "front_goal": "in_front_of_goal({z})", "range": "distance_to_goal({z}) <= 25",
           "far": "distance_to_goal({z}) > 30", "wing": "on_wing({z})"}
_PRESSURE = {"PRESSED": "opponents_near(obs) >= 1", "PRESSED2": "opponents_near(obs) >= 2",
             "FREE": "opponents_near(obs) == 0", "SPACE": "space_ahead(obs)", "CLOSED": "not space_ahead(obs)",
             "ON_PATH": "on_ball_path(obs)"}
_SCORE = {"LEADS": "score_difference(obs) > 0", "TRAILS": "score_difference(obs) < 0",
          "LEVEL": "score_difference(obs) == 0", "LATE": "minute(obs) >= 75", "EARLY": "minute(obs) <= 15"}
# words an instruction may start with before its verb ("always shoot", "then simply pass")
_LEAD = {"always", "also", "just", "simply", "only", "please", "then", "now", "again", "still", "instead",
         "immediately", "quickly", "rather", "and", "try", "to", "first", "look", "for", "keep", "by", "all", "means",
         "use", "make", "play", "go"}
_PREPOSITIONS = {"in", "on", "with", "without", "off", "against", "at", "during", "after", "from", "inside",
                 "outside", "near", "within", "under", "for", "when", "once", "between", "behind", "beyond", "around",
                 "across", "close", "deep", "wide", "ahead", "where", "while", "whenever"}
_TRIVIAL = {"SELF", "PLAYERS", "TEAM", "WILL", "SHOULD", "WHENEVER"}   # "whenever you can": no condition
_RANKED = ("ORDER:",)


@dataclass
class Phrase:
    """One action of a clause: its concept, whether it is negated, and the tokens up to the next action."""

    action: str
    negated: bool = False
    words: list[Token] = field(default_factory=list)


def _atoms(tests: list[str]) -> list[str]:
    """The conjuncts of `tests`, each once, in one order (so two wordings of one condition write one guard)."""
    out: set[str] = set()
    for test in tests:
        if not test or test == "True":
            continue
        node = ast.parse(test, mode="eval").body
        parts = node.values if isinstance(node, ast.BoolOp) and isinstance(node.op, ast.And) else [node]
        out.update(ast.unparse(p) for p in parts)
    return sorted(out)


def _guard(tests: list[str]) -> str:
    return " and ".join(f"({t})" if isinstance(ast.parse(t, mode="eval").body, ast.BoolOp) else t
                        for t in _atoms(tests)) or "True"


_POSSESSION = ("BALL_HELD", "NO_BALL", "LOOSE")                 # whose ball it is, not what happened to it
_HOLDERS = ("OPP", "TEAMMATE", "TEAM", "SELF", "PLAYERS")


def _situation(tok: Token) -> bool:
    """Whether a word names a situation a condition can test."""
    c = tok.concept
    return c.startswith(("PLACE:", "DIST_", "MODE:", "ROLE:")) or c in _PRESSURE or c in _SCORE or \
        c in ("BALL_HELD", "NO_BALL", "LOOSE", "BALL_LOST", "BALL_WON", "SET_PIECE")


def _concepts(tokens: list[Token]) -> list[str]:
    return [t.concept for t in tokens if t.concept]


def _split(tokens: list[Token], words: tuple[str, ...]) -> list[list[Token]]:
    parts: list[list[Token]] = [[]]
    for tok in tokens:
        if tok.text in words:
            parts.append([])
        else:
            parts[-1].append(tok)
    return [p for p in parts if p]


def _chance(tokens: list[Token]) -> float | None:
    """The probability the likelihood words of a statement give ("likely", "can", "never"); None when it says
    none."""
    for tok in tokens:
        if tok.concept.startswith("CHANCE:"):
            return float(tok.concept.split(":")[1])
    for tok in tokens:
        if tok.concept == "NEG" and tok.text.split()[0] in ("never", "not ever"):
            return 0.0
        if tok.concept == "WILL":
            word = tok.text.split()[0]
            return 0.9 if word in ("will", "would") else 0.6 if word in ("usually", "often", "typically", "tends",
                                                                         "tend") else 0.3
    return None


def _base_form(tok: Token, gerund: bool = False, present: bool = False) -> bool:
    """Whether a verb token is in the form of an order ("shoot", "pass"; not "shots", "passes", "passed", nor
    "shooting" unless `gerund`: "keep running"), or with `present` of a present tense ("presses")."""
    word = tok.text.split()[0]
    if re.search(r"ed$", word) or re.search(r"ing$", word) and not gerund:
        return False
    return present or not (word.endswith("s") and not word.endswith("ss"))


def _action_phrases(tokens: list[Token]) -> list[Phrase]:
    """The actions of a part of a clause in order, each with the words that follow it; a negation applies to
    the action right after it. "Sprinting" after a movement is how it is done: sprint first, then move."""
    out: list[Phrase] = []
    pending = False
    for tok in tokens:
        if tok.concept in ("NEG", "CANNOT"):
            pending = True
            if out:
                out[-1].words.append(tok)
        elif tok.concept in ACTION:
            out.append(Phrase(tok.concept, pending))
            pending = False
        elif out:
            out[-1].words.append(tok)
    for p in out:
        for mod, becomes in _MODIFIED.get(p.action, {}).items():
            if any(t.concept == mod for t in p.words):
                p.action = becomes
                break
        if p.action in ("RUN_GOAL", "DRIBBLE") and _goes_back(p.words):
            p.action = "CARRY_BACK"
    moving = [i for i, p in enumerate(out) if p.action not in _STILL]
    for i, p in enumerate(out):
        if p.action == "SPRINT" and moving and moving[0] < i:
            out.insert(moving[0], out.pop(i))
            break
    return out


_FILLER = {"the", "ball", "it", "straight", "right", "all", "way"}


def _goes_back(words: list[Token]) -> bool:
    """Whether the words after a carry send it to our own end: "back" or "backwards" right after it, or "to" /
    "towards" our own goal or end; a negation ends the search, and "away from" or "out of" our goal do not."""
    for i, tok in enumerate(words):
        if tok.concept in ("NEG", "CANNOT"):
            return False
        before = words[i - 1] if i else None
        if tok.text == "back" and all(t.text in _FILLER for t in words[:i]):
            return True
        if tok.concept == "OWN_END":
            return before is None or before.text in _FILLER | {"back", "to", "towards", "toward", "into"}
    return False


_STILL = {"SPRINT", "RELEASE_SPRINT", "STAND", "SHOOT", "PASS", "SHORT_PASS", "LONG_PASS", "HIGH_PASS", "CLEAR",
          "SLIDE"}
_LOCATION = {"in", "inside", "within", "from", "near", "on", "at", "outside", "around"}


def _where(words: list[Token]) -> list[Token]:
    """The place, pressure, score and mode words of an action's words that say where or when it is done: a
    place after "into", "to", "towards" (or after any of them) is where the ball or the player goes, and a
    place counts only after "in", "from", "near" ... ; pressure and space always count."""
    out = []
    gone = False
    for i, tok in enumerate(words):
        if tok.concept == "TO":
            gone = True
        c = tok.concept
        if c in _PRESSURE or c in _SCORE or c.startswith("MODE:"):
            out.append(tok)
        elif c.startswith(("PLACE:", "DIST_")) and not gone:
            first = tok.text.split()[0]
            before = {t.text for t in words[max(0, i - 2):i]}
            if first in _LOCATION or before & _LOCATION or c.startswith("DIST_"):
                out.append(tok)
    return out


# Single-word actions by their seeds (uri_core/sim/wordnet.py), read in any inflection; LEXICON's phrases first.
CONCEPTS: dict[str, tuple[str, ...]] = {
    "SLIDE": ("tackle",),
    "SHOOT": ("shoot",),
    "DRIBBLE": ("dribble",),
    "SPRINT": ("sprint", "accelerate"),
    "RETREAT": ("retreat",),
}


class FootballGrammar:
    lexicon = LEXICON
    concepts = CONCEPTS

    # ------------------------------------------------------------------ the structure of a clause
    @staticmethod
    def _parts(clause: Clause) -> tuple[list[list[Token]], list[Token], bool]:
        """(conditions, main, unless) read from the clause's words: `if` / `when` segments, a leading segment
        that starts with a preposition and names no action ("In his own half, ...", "Off the ball, ..."), and
        a trailing "when ...". A clause that goes on from the one before it in the sentence and names no
        condition of its own shares that clause's conditions, and the places it names where it names none."""
        words = [t for t in clause.words if not t.concept.startswith(_RANKED)]
        cut = next((i for i, t in enumerate(words) if t.concept == "CONCESSIVE"), None)
        words = words[:cut]
        segments: list[list[Token]] = [[]]
        for tok in words:
            if tok.text == ",":
                segments.append([])
            else:
                segments[-1].append(tok)
        segments = [s for s in segments if s]
        conditions: list[list[Token]] = []
        main: list[Token] = []
        unless = False
        for n, seg in enumerate(segments):
            head = seg[0]
            if head.concept in ("COND", "UNLESS") and not main:
                unless = unless or head.concept == "UNLESS"
                body = seg[1:]
                if n == len(segments) - 1:      # "when X shoot": the main part starts at "then", a modal or a verb
                    start = next((i for i, t in enumerate(body) if i > 0 and (t.text == "then" or t.concept == "SHOULD"
                                                                               or t.concept in ACTION)), None)
                    if start is not None:
                        while start > 0 and body[start - 1].concept in ("SELF", "PLAYERS", "TEAM") or \
                                start > 0 and body[start - 1].concept.startswith("ROLE:"):
                            start -= 1
                        conditions.append(body[:start])
                        main += body[start:]
                        continue
                conditions.append(body)
            elif head.concept == "BEFORE" and not main and len(segments) > 1:
                # "Before you pass, ...": when about to pass, that is when the pass is possible
                conditions.append([Token(t.text, f"NEEDS:{t.concept}") for t in seg if t.concept in ACTION])
            elif not main and len(segments) > 1 and not any(t.concept in ACTION for t in seg) and \
                    head.text.split()[0] in _PREPOSITIONS:
                conditions.append(seg[1:] if head.text in _PREPOSITIONS else seg)
            else:
                inner = next((i for i, t in enumerate(seg) if i > 0 and t.concept in ("COND", "UNLESS")), None)
                if inner is not None:
                    unless = unless or seg[inner].concept == "UNLESS"
                    tail = seg[inner + 1:]
                    # "have a shot whenever you can and push forward": the condition ends before the next order
                    stop = next((j for j, t in enumerate(tail) if j > 0 and t.concept in ACTION
                                 and tail[j - 1].text == "and"), None)
                    conditions.append(tail[:stop - 1] if stop is not None else tail)
                    seg = seg[:inner] + (tail[stop - 1:] if stop is not None else [])
                main += seg
        if not conditions and clause.previous is not None:
            before, before_main, _ = FootballGrammar._parts(clause.previous)
            places = [t for t in before_main if t.concept.startswith(("PLACE:", "DIST_"))]
            own = any(t.concept.startswith(("PLACE:", "DIST_")) for t in main)
            conditions = before + ([places] if places and not own else [])
        return conditions, main, unless

    # ------------------------------------------------------------------ conditions as code
    def predicates(self, tokens: list[Token], zone: str = "my_zone(obs)", state: str = "obs",
                   subject: bool = False) -> list[str]:
        """The tests the words of one condition part name, in order; a place test applies to `zone`. A role is
        a test where it is the subject of another test ("the goalkeeper has the ball"), or of the instruction
        (`subject`: "a wide player near the box should ...")."""
        out: list[str] = []
        concepts = _concepts(tokens)
        actor = last = ""
        negated = any(c in ("NEG", "CANNOT") for c in concepts)
        role = role_concept = ""
        modes: list[str] = []
        defending = False
        for tok in tokens:
            c = tok.concept
            if tok.text in ("defending", "against", "conceding", "facing", "defend"):
                defending = True
            if c in ("OPP", "TEAMMATE", "TEAM", "SELF", "PLAYERS", "BALL") or c.startswith("ROLE:"):
                if not actor and c.startswith("ROLE:"):
                    role, role_concept = _ROLES[c], c
                actor, last = actor or c, c
            elif c == "BALL_HELD":
                out.append({"OPP": f"they_have_ball({state})", "TEAMMATE": f"teammate_has_ball({state})",
                            "TEAM": f"we_have_ball({state})"}.get(last, f"i_have_ball({state})"))
            elif c == "COUNTER":
                out.append(f"they_have_ball({state})" if last == "OPP" else f"we_have_ball({state})")
            elif c == "NO_BALL":
                out.append(f"not i_have_ball({state})")
            elif c == "LOOSE":
                out.append(f"ball_is_loose({state})")
            elif c == "BALL_LOST":
                out.append(f"they_have_ball({state})")
            elif c == "BALL_WON":
                out.append(f"we_have_ball({state})")
            elif c.startswith("PLACE:"):
                where = f"ball_zone({state})" if actor == "BALL" else zone
                out.append(_PLACES[c.split(":")[1]].format(z=where))
            elif c.startswith("DIST_LE:"):
                out.append(f"distance_to_goal({zone}) <= {c.split(':')[1]}")
            elif c.startswith("DIST_GT:"):
                out.append(f"distance_to_goal({zone}) > {c.split(':')[1]}")
            elif c in _PRESSURE:
                out.append(_PRESSURE[c].replace("obs", state))
            elif c in _SCORE:
                out.append(_SCORE[c].replace("obs", state))
            elif c.startswith("MODE:"):
                modes.append(c.split(":")[1])
            elif c == "SET_PIECE":
                out.append(f"game_mode({state}) != 'Normal'")
            elif c.startswith("NEEDS:"):
                need = self._needs(c.split(":")[1], False)
                if need:
                    out.append(need)
        if modes:
            side = f"not we_have_ball({state})" if defending else f"not they_have_ball({state})"
            test = f"game_mode({state}) == '{modes[0]}'" if len(modes) == 1 else \
                f"game_mode({state}) in ({', '.join(repr(m) for m in dict.fromkeys(modes))})"
            out.append(f"{test} and {side}")
        if role and (out or subject and next((t.concept for t in tokens if t.concept), "") == role_concept):
            out.insert(0, role)
        if negated and len(out) == 1:
            out = [f"not ({out[0]})"]
        return list(dict.fromkeys(out))

    def condition(self, parts: list[list[Token]], zone: str = "my_zone(obs)", state: str = "obs",
                  subject: list[Token] | None = None) -> str | None:
        """One guard for all condition parts (and within a part "or"); None when a part names nothing the
        grammar knows. `subject` is the instruction's subject, where a role alone is a test."""
        tests: list[str] = []
        for part in parts:
            if any(t.concept in ("ANAPHORA", "COMPARATIVE") for t in part):
                return None
            alternatives = []
            for alt in _split(part, ("or",)):
                found = self.predicates(alt, zone, state, subject=part is subject)
                if not found and set(_concepts(alt)) <= _TRIVIAL:
                    found = ["True"]
                if not found:
                    return None
                alternatives.append(" and ".join(found))
            test = alternatives[0] if len(alternatives) == 1 else \
                " or ".join(f"({a})" if " and " in a else a for a in alternatives)
            if test not in tests:
                tests.append(test)
        tests = [t for t in tests if t != "True"]
        if not tests:
            return "True"
        return " and ".join(f"({t})" if " or " in t and len(tests) > 1 else t for t in tests)

    # ------------------------------------------------------------------ reading a clause
    def read(self, clause: Clause) -> list[Statement]:
        conditions, main, unless = self._parts(clause)
        concepts = _concepts(main)
        if any(c.startswith("VALUE:") for c in concepts):
            return self._reward(clause, conditions, main, unless)
        if self._instruction(main) or clause.rank is not None and self._judged(main):
            return self._policy(clause, conditions, main, unless)
        return self._dynamics(clause, conditions, main, unless)

    @staticmethod
    def _instruction(main: list[Token]) -> bool:
        """An imperative ("shoot", "never dive in"), "should" with a player as subject, or a player named by a
        role in the present tense ("the defenders retreat"). A relative clause ("a pass that ...") is none."""
        rest = [t for t in main if t.concept not in ("SHOULD", "WHENEVER", "KEEP") and t.text not in _LEAD]
        while len(rest) > 1 and rest[0].concept.startswith(("PLACE:", "DIST_")) and rest[1].concept in ACTION:
            rest = rest[1:]                             # "..., between the posts, just shoot": the place, then the order
        if rest and rest[0].concept in ("NEG", "CANNOT"):
            rest = [t for t in rest[1:] if t.concept != "SHOULD" and t.text not in _LEAD]
        if rest and rest is not main and len(rest) < len(main) and main[0].text in _LEAD and \
                rest[0].text in ("a", "an", "the"):
            rest = rest[1:]                             # "look for a pass", "use the dribble"
        if rest and rest[0].concept in ACTION:
            return _base_form(rest[0], gerund=bool(main) and main[0].text in ("keep", "continue", "start", "begin"))
        for i, tok in enumerate(main):
            if tok.concept in ACTION:
                before = main[:i]
                if any(t.concept == "SHOULD" for t in before):
                    return not any(t.concept == "OPP" for t in before[:next(j for j, t in enumerate(before)
                                                                              if t.concept == "SHOULD")])
                if any(t.text in ("that", "which", "who", "whom", "where") for t in before):
                    return False
                named = [t for t in before if t.concept.startswith("ROLE:") or t.concept == "PLAYERS"]
                return bool(named) and len(before) <= 4 and _base_form(tok, present=True) and \
                    not any(t.concept == "WILL" for t in before)
        return False

    @staticmethod
    def _judged(main: list[Token]) -> bool:
        """ "The slide tackle is a last resort": an action named, then judged by its rank."""
        return bool(main) and any(t.concept in ACTION for t in main[:3]) and any(t.text in ("is", "are") for t in main)

    @staticmethod
    def _statement(kind: str, clause: Clause, guard: str, body: list[str], name: str) -> Statement:
        lines = [f"if {guard}:", *("    " + b for b in body)] if guard != "True" else body
        return Statement(kind, lines, clause.rank, clause.sentence, title=clause.text, name=name)

    @staticmethod
    def _topic(clause: Clause) -> list[Token]:
        """The set piece an earlier sentence of the paragraph named, for instructions that name none."""
        for earlier in reversed(clause.earlier):
            modes = [t for t in earlier.words if t.concept.startswith("MODE:") or t.concept == "SET_PIECE"]
            if modes:
                lead = [t for t in earlier.words if t.text in ("defending", "against")]
                return [*lead, *modes]
        return []

    @staticmethod
    def _possession(clause: Clause) -> list[Token]:
        """Whose ball an earlier sentence of the paragraph named ("Sprinting with the ball is fast ..."), with
        the holder it named nearest before it; none from a statement of worth ("Losing the ball is costly")."""
        for earlier in reversed(clause.earlier):
            if any(t.concept.startswith("VALUE:") for t in earlier.words):
                continue
            for i, tok in enumerate(earlier.words):
                if tok.concept in _POSSESSION:
                    holder = [t for t in earlier.words[:i] if t.concept in _HOLDERS][-1:]
                    return [*holder, tok]
        return []

    def _takes_possession(self, clause: Clause, parts: list[list[Token]], subject: list[Token],
                          phrases: list[Phrase]) -> bool:
        """Whether an instruction takes its paragraph's possession: it names none of its own, nor a set piece
        or another holder, its verbs need none, each condition it has names a situation, and it does not turn
        away from what came before ("Otherwise, ...", "If not, ...")."""
        named = [t for part in parts for t in part]
        if any(t.concept in _POSSESSION or t.concept.startswith("MODE:") or t.concept == "SET_PIECE" for t in named):
            return False
        if any(t.concept in ("OPP", "TEAMMATE", "TEAM") for t in subject):
            return False
        if any("_ball(" in self._needs(p.action, False) for p in phrases):
            return False
        if not all(any(_situation(t) for t in part) for part in parts if part):
            return False
        text = " ".join(t.text for t in clause.words)
        if re.search(r"\b(?:otherwise|else|if not|failing (?:that|this))\b", text):
            return False
        return bool(self._possession(clause))

    @staticmethod
    def _antecedent(clause: Clause) -> list[Token]:
        """The role that "he" stands for: the subject of an earlier sentence of the paragraph."""
        for earlier in reversed(clause.earlier):
            first = next((t for t in earlier.words if t.concept), None)
            if first is not None and first.concept.startswith("ROLE:"):
                return [first]
        return []

    def _policy(self, clause: Clause, conditions: list[list[Token]], main: list[Token], unless: bool) -> list[Statement]:
        main, aside = self._contrast(main)
        later: list[Phrase] = []
        if clause.relative == "before":          # "release the sprint before a pass": before you pass
            cut = next(i for i, t in enumerate(main) if t.concept == "BEFORE")
            later = _action_phrases(main[cut + 1:])
            main = main[:cut]
        found = _action_phrases(main)
        if not found:
            return []
        first = next(i for i, t in enumerate(main) if t.concept in ACTION)
        modal = next((i for i, t in enumerate(main[:first]) if t.concept in ("SHOULD", "WILL")), first)
        subject = main[:modal]
        if any(t.concept == "OPP" for t in subject[:2]):
            return []  # what the opponents do is not the learner's policy
        parts = list(conditions)
        if any(_situation(t) for t in subject):
            parts.insert(0, subject)
        elif [t for t in subject if t.concept == "SELF"] and not conditions:
            parts.insert(0, self._antecedent(clause))
        named_mode = any(t.concept.startswith("MODE:") or t.concept == "SET_PIECE" for part in parts for t in part)
        if not named_mode and not conditions:
            topic = self._topic(clause)
            if topic:
                parts.append(topic)
        if self._takes_possession(clause, parts, subject, [*found, *later]):
            parts.append(self._possession(clause))
        guard = self.condition([p for p in parts if p], subject=parts[0] if parts else None)
        if guard is None:
            if clause.rank is None:
                return []
            guard = "True"  # a ranked rule whose condition cannot be read applies in its rank's turn
        if unless and guard != "True":
            guard = f"not ({guard})"
        set_piece = "game_mode(obs)" in guard
        leading = bool(main) and main[0].concept in ("NEG", "CANNOT") or clause.has("NEG_AFTER")
        tests = [guard] if guard != "True" else []
        for p in later:
            need = self._needs(p.action, set_piece)
            if need and need not in tests:
                tests.append(need)
        out: list[Statement] = []
        for p in found:
            extra = self.predicates(_where(p.words)) if p.words else []
            out.append(self._rule(clause, p, tests + [e for e in extra if not any(e in t for t in tests)], set_piece,
                                  p.negated or leading))
        for p in _action_phrases(aside):
            out.append(self._rule(clause, p, tests, set_piece, True))
        return out

    def _rule(self, clause: Clause, p: Phrase, tests: list[str], set_piece: bool, avoid: bool) -> Statement:
        need = self._needs(p.action, set_piece)
        tests = _atoms(tests)
        if need and need not in tests:
            tests.append(need)
        code = ACTION[p.action]
        body = [f"avoid({code})"] if avoid else [f"return {code}"]
        return self._statement("policy", clause, _guard(tests), body,
                               f"{'never_' if avoid else ''}{p.action.lower()}")

    @staticmethod
    def _contrast(main: list[Token]) -> tuple[list[Token], list[Token]]:
        for i, tok in enumerate(main):
            if tok.concept == "CONTRAST":
                return main[:i], main[i + 1:]
        return main, []

    @staticmethod
    def _needs(action: str, set_piece: bool) -> str:
        """What an action needs to make sense: the ball to play it, the ball not ours to go for it."""
        if action in _ON_BALL:
            return "not they_have_ball(obs)" if set_piece else "i_have_ball(obs)"
        if action in _OFF_BALL:
            return "not we_have_ball(obs)"
        if action == "SUPPORT":
            return "teammate_has_ball(obs)"
        if action == "RELEASE_SPRINT":
            return "sprinting(obs)"
        if action == "SPRINT":
            return "not sprinting(obs)"
        return ""

    # ------------------------------------------------------------------ worth
    def _reward(self, clause: Clause, conditions: list[list[Token]], main: list[Token], unless: bool) -> list[Statement]:
        values = [i for i, t in enumerate(main) if t.concept.startswith("VALUE:")]
        value = int(main[values[0]].concept.split(":")[1])
        subject = main[:values[0]]
        if not subject or any(t.concept in ("ANAPHORA", "COMPARATIVE") for t in subject):
            return []
        test = self._event(subject)
        if test is None:
            return []
        guard = self.condition(conditions)
        if guard is None:
            return []
        if unless and guard != "True":
            guard = f"not ({guard})"
        return [self._statement("reward", clause, _guard([test, guard]), [f"return {value}"],
                                f"reward_{'minus_' if value < 0 else ''}{abs(value)}")]

    def _event(self, tokens: list[Token]) -> str | None:
        """What happened in a step, as a test over (obs, action, nxt), from the words naming it."""
        concepts = _concepts(tokens)
        found = _action_phrases(tokens)
        if "GOAL_AGAINST" in concepts:
            return "conceded(obs, nxt)"
        if "BALL_LOST" in concepts:
            return " and ".join(["lost_ball(obs, nxt)", *self._places(tokens, "ball_zone(nxt)")])
        if "BALL_WON" in concepts or "INTERCEPT" in concepts:
            return "won_ball(obs, nxt)"
        text = " ".join(t.text for t in tokens)
        if found and found[0].action in ("RUN_GOAL", "ADVANCE") or re.search(r"\b(?:advanc|gain|progress)", text):
            return " and ".join(["gained_ground(obs, nxt)", *self._places(tokens, "ball_zone(nxt)")])
        if found:
            p = found[0]
            need = self._needs(p.action, False)
            test = "is_shot(action)" if p.action == "SHOOT" else f"action == {ACTION[p.action]}"
            return " and ".join([test, *([need] if need else []), *self._places(tokens, "my_zone(obs)")])
        if "GOAL_FOR" in concepts:
            return "scored(obs, nxt)"
        return None

    def _places(self, tokens: list[Token], zone: str) -> list[str]:
        out: list[str] = []
        for tok in tokens:
            if tok.concept.startswith(("PLACE:", "DIST_")) or tok.concept in _SCORE:
                out += self.predicates([tok], zone)
        return list(dict.fromkeys(out))

    # ------------------------------------------------------------------ facts
    def _dynamics(self, clause: Clause, conditions: list[list[Token]], main: list[Token], unless: bool) -> list[Statement]:
        concepts = _concepts(main)
        if "COMPARATIVE" in concepts or "ANAPHORA" in concepts:
            return []
        acts = {p.action for p in _action_phrases(main)}
        if not acts and clause.previous is not None:    # "Dribbling slows him down but makes it harder ..."
            acts = {p.action for p in _action_phrases(self._parts(clause.previous)[1])}
        goal = any(t.concept in ("GOAL_FOR", "GOAL_AGAINST") for part in conditions for t in part)
        if goal:   # "after a goal is scored": the step in which a goal went in
            guard = "scored(obs, nxt) or conceded(obs, nxt)"
        else:
            found = self.condition(conditions)
            if found is None:
                return []
            guard = f"not ({found})" if unless and found != "True" else found
        places = self._places([t for t in main if t.concept.startswith(("PLACE:", "DIST_"))], "my_zone(obs)")
        chance = _chance(main)
        passes = acts & {"PASS", "SHORT_PASS", "LONG_PASS", "HIGH_PASS"}
        out: list[Statement] = []

        def rule(tests: list[str], body: str, name: str) -> None:
            out.append(self._statement("dynamics", clause, _guard(tests), [f"return {body}"], name))

        if passes and "FACING_TEAMMATE" in concepts and ("GOES_TO" in concepts or "TO" in concepts):
            rule(["is_pass(action)", "i_have_ball(obs)", guard],
                 "pass_to(teammate_in_direction(obs, obs.active_player, facing(obs)))", "pass_goes_where_he_faces")
        if passes and "BALL_LOST" in concepts and chance is not None:   # "a long ball often gives it away"
            named = " or ".join(f"action == {ACTION[a]}" for a in sorted(passes) if a != "PASS") or "is_pass(action)"
            rule([named if " or " not in named else f"({named})", "i_have_ball(obs)", guard], f"intercepted({chance})",
                 "pass_given_away")
        if "INTERCEPT" in concepts and chance is not None:
            if "MANY_OPPONENTS" in concepts:
                near = "opponents_near(nxt, ball_zone(nxt)) >= 2"
            elif "NEAR_RECEIVER" in concepts or "OPP" in concepts:
                near = "opponents_near(nxt, ball_zone(nxt)) >= 1"
            else:
                near = ""
            rule(["is_pass(action)", near, guard], f"intercepted({chance})", "pass_intercepted")
        if "SHOOT" in acts or "GOAL_CHANCE" in concepts:
            shot = ["is_shot(action)", "i_have_ball(obs)", *places, guard]
            if "FALLS" in concepts and ("DISTANCE" in concepts or "ANGLE" in concepts):
                factors = ["0.5"]
                if "DISTANCE" in concepts:
                    factors.append("falls_with(distance_to_goal(my_zone(obs)), 20)")
                if "ANGLE" in concepts:
                    factors.append("falls_with(angle_to_goal(my_zone(obs)), 45)")
                rule(shot, f"goal_chance({' * '.join(factors)})", "scoring_chance_falls")
            elif "SAVE" in concepts and any(c.startswith("QUANT:") for c in concepts):
                saved = float(next(c for c in concepts if c.startswith("QUANT:")).split(":")[1])
                rule(shot, f"goal_chance({round(1 - saved, 2)})", "keeper_saves")
            elif "SAVE" in concepts and chance is not None:       # "almost always saved"
                rule(shot, f"goal_chance({round(1 - chance, 2)})", "keeper_saves")
            elif "GOAL_FOR" in concepts and chance is not None:
                rule(shot, f"goal_chance({chance})", "shot_scores")
        if "SLIDE" in acts and "BALL_WON" in concepts and chance is not None:
            rule(["action == action_sliding", "not i_have_ball(obs)", guard], f"wins_ball({chance})", "slide_wins_ball")
        if "TAKE_BALL" in concepts and "OPP" in concepts and chance is not None and acts & {"DRIBBLE", "SPRINT"}:
            state = "dribbling(obs)" if "DRIBBLE" in acts else "sprinting(obs)"
            rule([state, "i_have_ball(obs)", guard], f"loses_ball({chance})", "hard_to_take_the_ball")
        if goal and "RESTART" in concepts and any(t.concept == "MODE:KickOff" for t in main):
            rule([guard], "restart('KickOff')", "kick_off_after_a_goal")
        if goal and "CONCEDING_TEAM" in concepts:
            rule([guard], "kickoff_by('conceding')", "conceding_team_kicks_off")
        return out
