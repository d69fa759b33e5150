% The scaling experiment's uniform POMDP (Fig. 8.5 of the dissertation):
% non-target objects added to the state space of kb/search/model.lp.
%
% Each extra_object(O) -- given as a run-time fact by
% domains/search/experiment.py, one per non-target object -- becomes a hidden
% factor O whose value is the object's location.  Nothing moves the objects
% (frame axiom) and the observations (target detected or not) say nothing
% about them: the uniform POMDP has no knowledge that links objects, so they
% only enlarge the space it plans over (|locations| times per object).  The
% initial belief over each is uniform (indifference).  SARP keeps its POMDP
% and puts the same objects in its Markov network instead.
factor(O) :- extra_object(O).
value(O, L) :- extra_object(O), location(L).
factor_order(O, 3) :- extra_object(O).
#defined extra_object/1.
