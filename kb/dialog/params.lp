% Numbers of the dialog POMDP (hand-written; read by kb/dialog/model.lp).
% The dissertation is the specification; where the original code differs,
% /work/shared/original-parameters.md §1 records it.

% Costs of asking: a wh-question ("What should I deliver?") costs 1.5, a
% yes/no confirmation ("Is it coffee?") costs 1.
wh_cost("-1.5").
confirm_cost("-1").

% Reports end the dialog: the robot acts on its guess.  A correct report
% earns the big bonus, any mismatch the big penalty (+-40 as in the code's
% PR 4, the version closest to the dissertation; other versions used 50 or 100).
report_bonus("40").
report_penalty("-40").

% Recognition of the answer to a wh-question: 0.8 correct at the
% dissertation's sizes (up to wh_base_size values of the factor), then one
% percentage point less for each further value, never below wh_floor.
% Wrong answers share the rest uniformly (indifference).
wh_base_size(3).
wh_accuracy_percent(80).
wh_decay_percent(1).
wh_floor_percent(30).

% The curve above is the dissertation's (the default).  The original code
% (original-parameters.md 1.1) used P(correct) = 1/n^0.3 for a factor of n
% values (0.660 for 4, 0.617 for 5, 0.584 for 6): `wh_accuracy_form(code)`
% selects it (an ablation; `kbsdm experiment dialog --wh-accuracy code`).
% It matters: with the dissertation's 0.8 a repeated wh-question tells more
% per unit of cost than a confirmation, so the optimal dialog policy rarely
% confirms, and the knowledge track (moved only by confirmations) stays put.
wh_accuracy_form(dissertation).
% 1/n^0.3 to four decimals, for factors of up to 32 values.
wh_code_accuracy(2, "0.8123"). wh_code_accuracy(3, "0.7192"). wh_code_accuracy(4, "0.6598").
wh_code_accuracy(5, "0.6170"). wh_code_accuracy(6, "0.5842"). wh_code_accuracy(7, "0.5578").
wh_code_accuracy(8, "0.5359"). wh_code_accuracy(9, "0.5173"). wh_code_accuracy(10, "0.5012").
wh_code_accuracy(11, "0.4871"). wh_code_accuracy(12, "0.4745"). wh_code_accuracy(13, "0.4633").
wh_code_accuracy(14, "0.4531"). wh_code_accuracy(15, "0.4438"). wh_code_accuracy(16, "0.4353").
wh_code_accuracy(17, "0.4274"). wh_code_accuracy(18, "0.4202"). wh_code_accuracy(19, "0.4134").
wh_code_accuracy(20, "0.4071"). wh_code_accuracy(21, "0.4012"). wh_code_accuracy(22, "0.3956").
wh_code_accuracy(23, "0.3904"). wh_code_accuracy(24, "0.3854"). wh_code_accuracy(25, "0.3807").
wh_code_accuracy(26, "0.3763"). wh_code_accuracy(27, "0.3720"). wh_code_accuracy(28, "0.3680").
wh_code_accuracy(29, "0.3642"). wh_code_accuracy(30, "0.3605"). wh_code_accuracy(31, "0.3569").
wh_code_accuracy(32, "0.3536").

% A yes/no answer is right with probability 0.8.
confirm_accuracy("0.8").

discount("0.999").
