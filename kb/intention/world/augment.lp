% Active data augmentation of LCORPP (dissertation Algorithms 2 and 3),
% read by `kbsdm experiment intention --augment` (domains/intention/augment.py).
%
% The robot starts with no training data.  Every interaction adds the
% person's trajectory with the label the robot concluded (its report) to the
% data set; after every K interactions the classifier is retrained, its
% confusion matrix C' recomputed by cross-validation on the data set, and the
% classifier rules rewritten.  Retraining stops for good once
% SSUB(C' - C) <= epsilon: the sum over the four cells of the absolute
% differences between the row-normalised new and previous confusion matrices.
% Each batch is measured on --trials further people (who do not feed the data).

% Batches the results are reported for (the dissertation's Fig. 7.6 shows four).
augment_batches(4).

% K: interactions between two retrainings (the data set has 123 trajectories,
% so 30 people per round still bring mostly new ones).
augment_interactions(30).

% The stopping threshold epsilon (a rate difference summed over four cells).
augment_epsilon("0.05").
