% Settings of the dual-track dialog manager (hand-written; read by
% planners/dialog.py, not by the POMDP compiler).  The dissertation's
% Algorithm 1: the knowledge track triggers augmentation when the unknown
% marginal of b+ exceeds tau_b(|KB|) or the entropy-fluctuation counter
% exceeds Delta(|KB|); the whole request is re-asked when H(b) > h.
% |KB| is the number of states of the dialog POMDP (tasks x items x
% recipients + term), as in the original experiments (17, 26, 37).

% tau_b(|KB|) = 1/(1+e^-k) - 1/k with k = floor(sqrt(|KB|)) (the
% dissertation).  `code` selects the original PR 4 form 1 - tau_b (an
% ablation; /work/shared/original-parameters.md section 1.3).
belief_threshold_form(dissertation).

% Delta(|KB|) = max(0, k - fluctuation_offset): the dissertation's
% max(0, floor(sqrt(|KB|))) with offset 0.
fluctuation_offset(0).

% Entropy fluctuation looks at the entropies of the last N beliefs.
fluctuation_window(3).

% Rewording threshold h(x) = A x^2 + B x + C in nats, x = items x recipients
% of the dialog track (the original code's fitted curve; the dissertation
% gives no number).  The uniform prior is above it, so every dialog opens
% with "How can I help you?".  The fit covers x = 9..36; past its peak
% (x = 43.7, h = 3.21) the manager holds h there (planners/dialog.py).
reword_entropy("-0.00104921", "0.0916123", "1.21017").

% A dialog ends with the most likely request after this many turns (the
% original code's limit).
max_turns(50).

% Lexicon of the answers (word/3 as in entities.lp): polar answers and words
% that are never a name.
word(yes, polar, yes).  word(yeah, polar, yes).  word(yep, polar, yes).
word(sure, polar, yes). word(right, polar, yes). word(correct, polar, yes).
word(ok, polar, yes).   word(okay, polar, yes).
word(no, polar, no).    word(nope, polar, no).   word(never, polar, no).
word(wrong, polar, no). word(nah, polar, no).
filler(a; an; the; to; for; of; is; it; its; s; his; her; name;
       please; i; me; my; want; would; like; can; you; could;
       some; and; this; that; he; she; called; named; person;
       thing; item; recipient; meant; mean; m; am; was; well).

% Words that shape how an answer is read (English function words; the parser
% reads them before the frame, domains/dialog/language.py AnswerWords).
% Negations negate what follows ("not bob" to "Is it for bob?" is no; "don't"
% is heard as `don t`); `not` is an ASP keyword, hence the string.
negation("not"; n; don; dont; doesn; doesnt; didn; didnt; isn; isnt;
         aren; arent; wasn; wasnt; cannot; nobody; none; nothing; neither; nor).
% Words of an uncertain answer ("no idea", "dunno", "maybe"): noise.
doubt(know; idea; dunno; unsure; maybe; perhaps; remember; forgot; guess; clue).
% Words uncertain only right after a negation ("I don't know", "not sure"; but
% "yes I know", "sure").
doubt_after_negation(know; remember; sure).
% Words that only strengthen a negation ("absolutely not", "not at all").
intensifier(absolutely; really; definitely; certainly; at; all; of; course; way;
            t; do; does; did; think; so; quite; exactly).
% Further words never proposed as a name (nor are the words above).
never_name(sure; or; but; if).
% The longest name learned from several words ("Nate Smith" -> nate_smith).
max_name_words(3).
% The longest name learned, in characters of the constant written.
max_name_letters(40).

% The fixed-N baseline of the experiments augments after N turns (N = 8,
% the best of the original code's sweep N = 2..8).
fixed_augmentation_turns(8).

% The knowledge track's own confirming questions for the unknowns ("Is the
% recipient someone I don't know?" = confirm(recipient, unknown) of the
% knowledge-track model).  Their answers move b+ (b+ is updated only by
% confirming questions, as Algorithm 1 says); the b+ test above
% (the unknown marginal exceeds tau_b) then decides the augmentation.
%   algorithm1: never asked; delta > Delta augments at once, the sort chosen
%               by b+ (which only the dialog policy's confirmations move).
%   trigger:    delta > Delta starts a check instead of augmenting.
%   report:     as trigger, and the sorts no check has cleared in this dialog
%               are checked before the dialog track reports.
% Used by the dual-track agent only (the baselines keep one trigger each).
knowledge_confirmation(report).

% A check clears a sort when the likelihood ratio of its answers (the odds of
% the sort's unknown marginal of b+ now, over the odds when the check began)
% falls below this ratio.  With yes/no answers right 0.8 of the time each
% answer multiplies the odds by 4 or 1/4: 1/10 clears after two more denials
% than confirmations (a Wald sequential test; tau_b is its upper bound).
knowledge_rejection_ratio("1/10").
