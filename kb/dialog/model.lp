% The dialog POMDP of the dissertation, lifted over the entities of
% entities.lp (and learned.lp): state task x item x recipient, plus the
% terminal state `term` entered by a report.  Numbers are in params.lp.
%
% The same files give the knowledge-track twin: `--set track=knowledge`
% adds the value `unknown` to item and recipient (a requested entity the
% KB does not know), with its confirmations, observations and reports.

#external param(track, knowledge).

% ---- state ---------------------------------------------------------------
factor(F) :- sort(F).
factor_order(task, 1).  factor_order(item, 2).  factor_order(recipient, 3).
value(task, T) :- task(T).
value(item, I) :- item(I).
value(recipient, R) :- recipient(R).
value(item, unknown) :- param(track, knowledge).
value(recipient, unknown) :- param(track, knowledge).
value_order(F, unknown, 1) :- value(F, unknown).   % always last

terminal(term).

% ---- actions -------------------------------------------------------------
action(ask(F)) :- factor(F).                              % wh-question
action(confirm(F, V)) :- value(F, V).                     % yes/no question
action(report(T, I, R)) :- value(task, T), value(item, I), value(recipient, R).

% ---- observations --------------------------------------------------------
observation(heard(F, V)) :- value(F, V).   % the answer names a value of F
observation(yes; no; none).

% ---- transitions ---------------------------------------------------------
% Questions do not change the request (frame axiom); a report ends the dialog.
terminates(report(T, I, R)) :- action(report(T, I, R)).

% ---- observation model (holds/2 tests the state reached) -----------------
size(F, N) :- factor(F), N = #count { V : value(F, V) }.
% beyond the base size, accuracy falls by the decay per extra value, down to the floor
wh_decayed(F, A - D * (N - B)) :- size(F, N), wh_base_size(B), wh_accuracy_percent(A),
                                  wh_decay_percent(D), N > B.
wh_percent(F, P) :- wh_decayed(F, P), wh_floor_percent(L), P >= L.
wh_percent(F, L) :- wh_decayed(F, P), wh_floor_percent(L), P < L.
wh_percent(F, A) :- size(F, N), wh_base_size(B), wh_accuracy_percent(A), 1 < N, N <= B.
wh_percent(F, 100) :- size(F, 1).          % a single value is always heard right

% wh_accuracy_form (params.lp) picks the dissertation's curve or the code's 1/n^0.3
wh_probability(F, (P, 100)) :- wh_percent(F, P), wh_accuracy_form(dissertation).
wh_probability(F, Q) :- size(F, N), N > 1, wh_code_accuracy(N, Q), wh_accuracy_form(code).
wh_probability(F, 1) :- size(F, 1), wh_accuracy_form(code).
% the code's table ends at 32 values: a larger factor leaves the KB without an answer set
:- wh_accuracy_form(code), size(F, N), N > 1, not wh_code_accuracy(N, _).

observes(ask(F), heard(F, V)) :- action(ask(F)), value(F, V).
pr_obs(ask(F), heard(F, V), Q) :- wh_probability(F, Q), holds(F, V).

observes(confirm(F, V), (yes; no)) :- action(confirm(F, V)).
pr_obs(confirm(F, V), yes, P) :- action(confirm(F, V)), confirm_accuracy(P), holds(F, V).
pr_obs(confirm(F, V), no, P) :- action(confirm(F, V)), confirm_accuracy(P), not holds(F, V).

observes(report(T, I, R), none) :- action(report(T, I, R)).

% ---- rewards -------------------------------------------------------------
reward(ask(F), C) :- action(ask(F)), wh_cost(C).
reward(confirm(F, V), C) :- action(confirm(F, V)), confirm_cost(C).
correct(report(T, I, R)) :- action(report(T, I, R)),
                            holds(task, T), holds(item, I), holds(recipient, R).
reward(A, B) :- correct(A), report_bonus(B).
reward(report(T, I, R), P) :- action(report(T, I, R)), not correct(report(T, I, R)),
                              report_penalty(P).

% ---- initial belief: uniform over the requests ---------------------------
% `term` gets 0 (the dissertation); the original code also gave it mass.
initial(uniform).
