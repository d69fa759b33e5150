% Simulated search environments and detector (domains/search/world.py).
%
% The dissertation reports no detector or placement numbers (see
% ../shared/original-parameters.md, SARP section: "Not found: ... any
% detection-accuracy number beyond the 0.7 prior/threshold"); these are the
% assumptions of this re-implementation.  Override them per experiment.

% Probability that an object whose relation partner is already placed is put
% at the partner's location (otherwise its location is uniform).
colocation("0.85").

% The detector's two rates (the POMDP's observation model reads the same
% facts, model.lp).  Chosen so that the predefined sweep, whose success
% depends on nothing but the detector (it looks everywhere, then reports the
% filtered argmax), succeeds about as often as in the dissertation's
% Table 8.1 (0.72): with these rates it measures 0.70 on 240 pilot trials and
% 0.675 on 6000 (seed 0); the earlier assumption 0.9 / 0.01 gives 0.93, and
% 0.8 / 0.1 gave 0.70 too but put the other agents' success further from the
% Table (docs/experiments/search.md).
% Pr(an object present at the robot's location is detected there).
detector_accuracy("0.7").

% Pr(an object type of the room that is absent from the location is reported).
detector_false_positive("0.1").

% Pr(a true relation between two detected objects is reported).
detector_relation_accuracy("0.8").
