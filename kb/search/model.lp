% The SARP target-search POMDP (dissertation, chapter 8) in the model
% vocabulary (kb/lib/pomdp.lp, docs/kb-language.md).
%
% A robot searches for one target object among the locations of map.lp.  The
% target's location is hidden; the robot's location is observable (MOMDP).
% Going to a neighbouring location costs `move_cost` per unit of distance
% (-10 per move in the dissertation); at the location reached the detector
% reports `detected` or `not_detected` (accuracy from world.lp, the same
% numbers the simulated detector of domains/search/world.py uses).
% report(L) ends the search: +100 when the target is at L, -100 otherwise.
% SARP (planners/search.py) biases this POMDP's belief with the scene-graph
% posterior Pr(Q | V) after `detected`.

% ---- numbers (the dissertation's, ../shared/original-parameters.md) -------
move_cost(-10).          % reward per unit of distance moved
% report(L): +S with the target at L, -S with the target elsewhere.  S is the
% dissertation's 100 unless the run-time parameter `report_stake` says
% otherwise (`kbsdm compile kb/search --set report_stake=70`): the cost-success
% frontier of domains.search.frontier solves the model at several stakes.
#external param(report_stake, S) : S = 1..1000.
report_stake(S) :- param(report_stake, S).
report_stake(100) :- not param(report_stake, _).
report_reward(S) :- report_stake(S).
report_penalty(-S) :- report_stake(S).
% go(L) to a location that is not a neighbour leaves the robot where it is
% (the compiler's self-loop for an illegal action; its observation is taken
% again at the robot's location) and costs one move.  The SARP prototype does
% the same: transition rows without a move are the identity and every go
% action has the one go cost (gnn@befc711:utils/generator.py:71-104, 140-149,
% ../shared/original-parameters.md section 4), there -5, here the
% dissertation's -10.  (An earlier version of this file assumed -100.)
illegal_move(-10).
discount("0.99").

% ---- state -----------------------------------------------------------------
neighbour(L1, L2, D) :- edge(L1, L2, D).
neighbour(L2, L1, D) :- edge(L1, L2, D).
% Every location must be reachable from the start: a map cut in two leaves
% the predefined sweep no walk and a target beyond the cut unfindable.  With
% an unreachable location `kbsdm check` stops at this constraint ("a
% constraint holds in every state"); the experiment names the locations
% (domains.search.experiment.check_map).
reachable(L) :- start(L).
reachable(L2) :- reachable(L1), neighbour(L1, L2, _).
:- location(L), not reachable(L).

factor(target).   value(target, L) :- location(L).
factor(robot).    value(robot, L) :- location(L).
factor_order(target, 1).  factor_order(robot, 2).
observable(robot).
terminal(term).

% ---- actions ---------------------------------------------------------------
action(go(L)) :- location(L).
action(report(L)) :- location(L).

% go(L) is legal from a neighbour of L; it moves the robot for sure and leaves
% the target where it is (frame axiom).
legal(go(L)) :- neighbour(R, L, _), holds(robot, R).
illegal_reward(P) :- illegal_move(P).
random(go(L), robot) :- location(L).
pr(go(L), robot, L, 1) :- location(L).
terminates(report(L)) :- location(L).

% ---- observations (holds/2 tests the state reached) ------------------------
% Each observation names the robot's location, so it reveals the observable
% factor (MOMDP).  A report yields obs(R, not_applicable) (its next state is
% `term`, but the compiler asks for a distribution in every next state); the
% terminal state has its own observation, not_applicable.
observation(obs(L, (detected; not_detected; not_applicable))) :- location(L).
observation(not_applicable).

observes(go(L), (obs(R, detected); obs(R, not_detected))) :-
    location(L), holds(robot, R).
% Pr(detected | target at the robot's location) = detector_accuracy;
% Pr(detected | target elsewhere) = detector_false_positive (world.lp);
% not_detected gets the rest (indifference).
pr_obs(go(L), obs(R, detected), P) :-
    location(L), holds(robot, R), holds(target, R), detector_accuracy(P).
pr_obs(go(L), obs(R, detected), P) :-
    location(L), holds(robot, R), holds(target, T), T != R,
    detector_false_positive(P).
observes(report(L), obs(R, not_applicable)) :- location(L), holds(robot, R).
observes(A, not_applicable) :- action(A), holds(term).

% ---- rewards ---------------------------------------------------------------
reward(go(L), C * D) :- move_cost(C), neighbour(R, L, D), holds(robot, R).
reward(report(L), P) :- report_reward(P), holds(target, L).
reward(report(L), P) :- report_penalty(P), location(L), holds(target, T), T != L.

% ---- initial belief --------------------------------------------------------
% The robot is at the start; the target is anywhere (uniform, the POMDP's
% own prior; SARP adds the scene-graph reasoning on top).
initial(robot, L, 1) :- start(L).
