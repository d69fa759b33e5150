% kb/lib/pomdp.lp -- the reserved model vocabulary of kbsdm (loaded first by
% `kbsdm compile`; documented with examples in docs/kb-language.md).
%
% A knowledge base describes a POMDP (or MOMDP) with the predicates below.
% Numbers (probabilities, rewards, the discount) are written as strings holding
% an exact decimal or rational ("0.85", "17/20", "-1.5"), as clingo integers
% (1, -100), or as integer pairs (N, D) meaning N/D; they are read exactly.
%
% Declarations (facts or rules that do not depend on the state):
%   factor(F).            F is a state factor.
%   value(F, V).          V is a value of F (values are ordered as clingo orders terms).
%   value_order(F, V, N). optional: values sorted by N (default 0), then by term.
%   factor_order(F, N).   optional: factors with one first, sorted by N, then the others (by name).
%   observable(F).        F is seen exactly (MOMDP); factors are hidden by default.
%   special(S).           S is a state outside the factor product (e.g. `term`).
%   terminal(S).          S is a terminal special state (absorbing, zero reward).
%   action(A).            A is an action (lifted rules are fine: action(ask(F)) :- factor(F).).
%   observation(O).       O is an observation.
%   discount(P).          the discount factor, 0 < P <= 1.
%   #external param(Name, Value).   a run-time parameter (`--set Name=Value`).
%
% State-dependent rules: their bodies test the state with holds/2 (and holds/1
% for a special state); the compiler grounds once and keeps those tests.
%   :- holds(F, V), ...           prunes the states where the body holds.
%   legal(A) :- ...               precondition: A is legal where some rule holds
%                                 (an action without legal/1 rules is always legal).
%   illegal_reward(R).            reward of an illegal action (it then self-loops).
%   random(A, F) :- ...           F changes under A (uniform unless pr/4 says more).
%   pr(A, F, V, P) :- ...         Pr(F' = V | s, A) = P; implies random(A, F).
%                                 Mass left over is spread uniformly over the values
%                                 no rule names (P-log's principle of indifference);
%                                 factors that A does not change keep their value.
%   goto(A, S) :- ...             A moves to special state S (probability 1).
%   terminates(A) :- ...          A moves to the (unique) terminal special state.
%   observes(A, O) :- ...         O is in the observation range of A; in an
%                                 observation rule holds/2 tests the NEXT state.
%   pr_obs(A, O, P) :- ...        Pr(O | s', A) = P; the rest of the range by indifference.
%   reward(A, R) :- ...           R(s, A) = R (one value per action and state; default 0).
%   initial(F, V, P).             initial marginal of factor F (the rest by indifference);
%   initial(uniform).             the default: uniform over factor values;
%   initial(plog).                marginals of the P-log attributes named like factors.
%   initial(S, P).                initial probability of special state S (default 0).

#external holds(F, V) : value(F, V).
#external holds(S) : special(S).
special(S) :- terminal(S).

#defined factor/1.         #defined value/2.          #defined factor_order/2.
#defined observable/1.     #defined special/1.        #defined terminal/1.
#defined action/1.         #defined observation/1.    #defined discount/1.
#defined param/2.          #defined legal/1.          #defined illegal_reward/1.
#defined random/2.         #defined pr/4.             #defined goto/2.
#defined terminates/1.     #defined observes/2.       #defined pr_obs/3.
#defined reward/2.         #defined initial/1.        #defined initial/2.
#defined initial/3.       #defined value_order/3.
