% Multi-modal predicate identification (MPI) as a MOMDP built per query.
% Vocabulary: kb/lib/pomdp.lp (docs/kb-language.md).  Dissertation ch. 5;
% original code: shiqizhang6/perception_pomdp (see ../shared/original-parameters.md
% section 3 for every number used in this folder).
%
%   kbsdm compile kb/objects --set query=blue --set query=heavy --set dataset=sinapov14
%
% State: the fully observable robot-object status (6 values) x one hidden
% yes/no factor per QUERIED predicate (param(query, P)), plus `term`:
% 6 * 2^k + 1 states (25 for k = 2, 49 for k = 3).
% The "super-MOMDP" experiment adds IRRELEVANT predicates
% (param(irrelevant, P)): hidden factors that the behaviours perceive like the
% queried ones but that no report names (perception_pomdp@4ab4abf
% simulator_ijcai.py:370-409), so the model grows as 6 * 2^(k + n) + 1 while
% the question stays the same.
% The perception knowledge is `confusion(B, P, TP, FP, FN, TN)` facts
% (behaviour-level, cross-validated counts) written by `planners.objects`
% into a generated learned*.lp file; a behaviour with no counts for a
% predicate is uninformative about it (rate 1/2).

% ---- run-time parameters -------------------------------------------------
dataset(sinapov14; thomason16).
#external param(dataset, D) : dataset(D).
#external param(query, P) : predicate(P).
#external param(irrelevant, P) : predicate(P).
some_dataset :- param(dataset, _).
use(D) :- param(dataset, D).
% Without the parameter: the data set a generated learned*.lp file was learned
% from (`learned_dataset(D).`, written by `kbsdm objects learn`), else thomason16.
#defined learned_dataset/1.
#defined not_learned/2.   % (predicates of the data `learn` skipped, with the reason)
some_learned_dataset :- learned_dataset(_).
use(D) :- learned_dataset(D), not some_dataset.
use(thomason16) :- not some_dataset, not some_learned_dataset.   % the default behaviour set

% ---- state ---------------------------------------------------------------
factor(status).
observable(status).
factor_order(status, 0).
value(status, S) :- status(S).
value_order(status, S, N) :- status_order(S, N).

q(P) :- param(query, P).
irr(P) :- param(irrelevant, P), not q(P).
% hidden(P): a hidden factor of the state (queried or irrelevant).
hidden(P) :- q(P).
hidden(P) :- irr(P).
truth(yes; no).
factor(P) :- hidden(P).
factor_order(P, 1) :- hidden(P).
value(P, V) :- hidden(P), truth(V).
terminal(term).

% Value vectors t(P1, V1, t(P2, V2, ... nil)) over a predicate set K, in
% clingo's term order: K = h (every hidden predicate: readings, asking) and
% K = q (the queried ones: reports).  Without irrelevant predicates both are
% the same vectors.
in(h, P) :- hidden(P).
in(q, P) :- q(P).
qnext(K, P, Q) :- in(K, P), in(K, Q), P < Q, #false : in(K, R), P < R, R < Q.
qlast(K, P) :- in(K, P), #false : in(K, R), P < R.
qfirst(K, P) :- in(K, P), #false : in(K, R), R < P.
vec(K, P, t(P, V, nil)) :- qlast(K, P), truth(V).
vec(K, P, t(P, V, R)) :- qnext(K, P, Q), vec(K, Q, R), truth(V).
full(K, X) :- qfirst(K, P), vec(K, P, X).
elem(K, t(P, V, R), P, V) :- vec(K, P, t(P, V, R)).
elem(K, t(P, V, R), P2, V2) :- vec(K, P, t(P, V, R)), elem(K, R, P2, V2).
% X is not the (hidden) truth of the state.
mismatch(K, X) :- full(K, X), elem(K, X, P, V), not holds(P, V).

% ---- actions -------------------------------------------------------------
behaviour(B) :- use(D), behaviour(D, B).
action(B) :- behaviour(B).
action(reinit).
action(ask) :- use(D), asks(D), some_query.   % (no query: nothing to ask about)
some_query :- q(_).
action(report(X)) :- full(q, X).

% ---- transitions (status only; the predicates never change) ---------------
% moves(B, From, To): B takes the status From -> To with success_percent,
% else it stays (a grasp can fail).  B is legal only where it moves or loops.
pr(A, status, To, (N, 100)) :- action(A), moves(A, From, To), success_percent(A, N), holds(status, From).
pr(A, status, From, (100 - N, 100)) :- action(A), moves(A, From, To), success_percent(A, N), holds(status, From).
legal_in(A, From) :- action(A), moves(A, From, _).
legal_in(A, S) :- action(A), loops(A, S).
legal(A) :- legal_in(A, S), holds(status, S).
legal(ask) :- action(ask).
legal(report(X)) :- full(q, X).
terminates(report(X)) :- full(q, X).

% ---- observations (holds/2 tests the state reached) -----------------------
% A behaviour perceives the object only when it ends in its informative
% status (look and press: looked; grasp: grasped; ...); otherwise `na`.
% Its reading is a yes/no vector over the hidden predicates, each entry
% drawn from that predicate's row of the behaviour's confusion matrix,
% independently: Pr(o | s') = prod_P rate(B, P, o_P, s'_P).
observation(o(S, X)) :- status(S), full(h, X).
observation(o(S, na)) :- status(S).
observation(o(S, X)) :- status(S), full(q, X), action(ask).   % (answers: see ask below)
observation(done).

#defined confusion/6.   % (facts of a generated learned*.lp file, when there is one)
rate(B, P, yes, yes, TP, TP + FN) :- behaviour(B), hidden(P), confusion(B, P, TP, FP, FN, TN), TP + FN > 0.
rate(B, P, no,  yes, FN, TP + FN) :- behaviour(B), hidden(P), confusion(B, P, TP, FP, FN, TN), TP + FN > 0.
rate(B, P, yes, no,  FP, FP + TN) :- behaviour(B), hidden(P), confusion(B, P, TP, FP, FN, TN), FP + TN > 0.
rate(B, P, no,  no,  TN, FP + TN) :- behaviour(B), hidden(P), confusion(B, P, TP, FP, FN, TN), FP + TN > 0.
% A row without counts (no positive, or no negative, test trial) is uninformative.
rate(B, P, O, yes, 1, 2) :- behaviour(B), hidden(P), confusion(B, P, TP, FP, FN, TN), TP + FN = 0, truth(O).
rate(B, P, O, no,  1, 2) :- behaviour(B), hidden(P), confusion(B, P, TP, FP, FN, TN), FP + TN = 0, truth(O).
has_confusion(B, P) :- confusion(B, P, _, _, _, _).
rate(B, P, O, T, 1, 2) :- behaviour(B), hidden(P), truth(O), truth(T), not has_confusion(B, P).

% pv(B, P, O, T, N, D): Pr(reading O | truth T) = N/D over the suffix from P.
pv(B, P, t(P, O, nil), t(P, T, nil), N, D) :- qlast(h, P), rate(B, P, O, T, N, D).
pv(B, P, t(P, O, RO), t(P, T, RT), N * N2, D * D2) :-
    qnext(h, P, Q), pv(B, Q, RO, RT, N2, D2), rate(B, P, O, T, N, D).

observes(B, o(S, X)) :- behaviour(B), informative(B, S), holds(status, S), full(h, X).
observes(A, o(S, na)) :- action(A), A != ask, holds(status, S), not informative(A, S).
observes(B, o(S, na)) :- behaviour(B), informative(B, S), holds(status, S), not some_query.
pr_obs(B, o(S, X), (N, D)) :- behaviour(B), informative(B, S), holds(status, S),
    qfirst(h, P), pv(B, P, X, T, N, D), full(h, T), not mismatch(h, T).

% Asking a person (Thomason16): the person is asked about the QUERIED predicates
% only (a vector over q), right with ask_accuracy, otherwise uniform over the
% other vectors (indifference); irrelevant predicates are never asked about, so
% the question is the same at every super-MOMDP level.  Without irrelevant
% predicates q and h are the same vectors.
observes(ask, o(S, X)) :- action(ask), holds(status, S), full(q, X).
pr_obs(ask, o(S, X), P) :- action(ask), use(D), ask_accuracy(D, P), holds(status, S), full(q, X), not mismatch(q, X).
observes(A, done) :- action(A), holds(term).

% ---- rewards ---------------------------------------------------------------
reward(A, C) :- action(A), A != ask, action_cost(A, C).
reward(ask, C) :- action(ask), use(D), ask_cost(D, C).
reward(report(X), R) :- full(q, X), use(D), report_reward(D, R), not mismatch(q, X).
reward(report(X), -R) :- full(q, X), use(D), report_reward(D, R), mismatch(q, X).

discount("0.99").

% ---- initial belief ---------------------------------------------------------
% The robot starts at the object on the table; predicate values are uniform.
initial(status, start, 1).
