% Tiger with three doors (QA 17): listening names the tiger's door with
% probability 0.85 (0.075 each other door); opening a door earns +10, or -100
% behind the tiger, and resets the tiger uniformly.  Every open leads back to
% the initial belief, the cycle on which SARSOP's trials stalled.
door(left; mid; right).
factor(tiger).
value(tiger, D) :- door(D).
action(listen).
action(open(D)) :- door(D).
observation(hear(D)) :- door(D).
random(open(D), tiger) :- door(D).
observes(A, hear(D)) :- action(A), door(D).
pr_obs(listen, hear(D), "0.85") :- holds(tiger, D).
reward(listen, -1).
reward(open(D), -100) :- holds(tiger, D).
reward(open(D), 10) :- door(D), holds(tiger, E), E != D.
discount("0.95").
initial(uniform).
