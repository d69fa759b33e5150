% Rewards of actions and reports.
%
% action_cost(A, R): the reward (a negative cost) of performing A.  A cost
% learned from a data set's action-cost table (`data_cost/2`, written by
% `planners.objects` into a generated learned*.lp file) replaces the default.
% Defaults: the costs hard-coded in perception_pomdp@4ab4abf
% src_py/constructor.py:448-466 (Thomason16 behaviours and reinit).  Sinapov14's
% poke, shake and tap have no default: their cost comes from the data's
% action_costs.txt (generate it with planners.objects.write_learned).
default_cost(look, "-0.5").
default_cost(grasp, "-22.0").
default_cost(lift, "-11.1").
default_cost(hold, "-1.0").
default_cost(lower, "-10.6").
default_cost(drop, "-9.8").
default_cost(push, "-22.0").
default_cost(press, "-22.0").
default_cost(reinit, "-10.0").
#defined data_cost/2.   % (facts of a generated learned*.lp file, when there is one)
has_data_cost(A) :- data_cost(A, _).
action_cost(A, C) :- data_cost(A, C).
action_cost(A, C) :- default_cost(A, C), not has_data_cost(A).

% An action outside its precondition leaves the status unchanged, and its
% observation model is unchanged (the vocabulary's rule), so an illegal look in
% `looked` would still read the object.  The original sends an illegal action
% to the terminal state, losing the report; here it costs twice the report
% reward, more than any information could be worth (a report gains at most
% R - (-R) = 2R), so the planner never buys readings with illegal actions.
illegal_reward(-2 * R) :- use(D), report_reward(D, R).

% Asking a person (Thomason16): right with 0.7 (constructor.py:380-386), cost 50
% (perception_pomdp@4e8d445 simulator_ijcai.py:390).
ask_accuracy(thomason16, "0.7").
ask_cost(thomason16, -50).

% A report is worth +R if every queried value is right, -R otherwise:
% 500 for Thomason16 (constructor.py:467-471), 100 for the Sinapov14 (ICRA)
% model on master (perception_pomdp@1caf409 src_py/constructor.py:384-386).
report_reward(thomason16, 500).
report_reward(sinapov14, 100).

% Random Plus acts until its accumulated cost reaches this budget, then
% reports: max_cost = 50 for Thomason16 (perception_pomdp@4ab4abf
% simulator_ijcai.py:246-316), i.e. about 3.9 behaviours at that data set's
% mean behaviour cost (12.74, the data's action_costs.txt).  The original has
% no Random Plus for Sinapov14 (its ICRA simulator runs pomdp, random and
% predefined only); its behaviours cost 3.35 on average (derived_models/
% action_costs.txt), so 50 would buy about 15 of them.  The same 3.9
% behaviours cost 13 there: the Sinapov14 budget (docs/experiments/objects.md
% shows the numbers with 50 too).
random_plus_budget(thomason16, 50).
random_plus_budget(sinapov14, 13).
