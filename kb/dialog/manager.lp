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

% The fixed-N baseline of the experiments augments after N turns (N = 8,
% the best of the original code's sweep N = 2..8).
fixed_augmentation_turns(8).
