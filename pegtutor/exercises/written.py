"""The written questions of notebooks 01-11: explanations in words, graded by the teacher.

Each notebook asks one, in a Markdown cell that starts ``**Written question NN.k**`` followed
by an answer cell (see ``pegtutor.classroom.editions``); the question's text here is the one
the notebook prints (``tests/test_written.py`` checks that they agree).  The rubric says what
earns each point; it is printed only in the teacher's edition, and nbgrader's formgrader
shows the answer cell beside it.  Registered with :func:`pegtutor.exercises.written`.
"""

from __future__ import annotations

from pegtutor.exercises import written

written(
    "01.why-discount",
    question="Value iteration converges from any starting V when gamma < 1. Explain why: what "
    "does one sweep do to the largest gap max_s |V(s) - V*(s)|, and which two facts about the "
    "max over actions and the rows of P does that rest on?",
    rubric="1 point: one sweep shrinks the largest gap by (at least) the factor gamma (a "
    "contraction in the max norm), so after k sweeps it is at most gamma^k times the first "
    "gap, whatever V_0 was. 1 point: the reasons: the max over actions changes by no more than "
    "the largest change of its arguments, and each row P[s, a, :] is a probability "
    "distribution, so the expected next value moves by no more than the largest gap. (Naming "
    "Banach's fixed-point theorem without the two facts: 1 point.)",
)

written(
    "02.why-terminal",
    question="A step into the goal (terminated) uses the target r, a step cut by the time limit "
    "(truncated) uses r + gamma max_b Q(s', b). Explain why they must differ, and what the "
    "learned Q-values would get wrong if a truncated step were treated as terminal.",
    rubric="1 point: after the goal there is no future return, so nothing is bootstrapped; a "
    "time limit is not part of the task: the state s' still has a future, so its value must "
    "be bootstrapped. 1 point: treating truncation as termination teaches that the states where "
    "episodes happen to be cut are worth only r: their values (and those of states leading to "
    "them) are biased, learning depends on the arbitrary step limit and the greedy policy can "
    "be wrong there.",
)

written(
    "03.why-tracking-fails",
    question="The tracker learns a colour model of the block from one box in the first frame. "
    "Name two situations in the demo videos that can make it lose the block, and explain for "
    "each what the colour model or the blob step gets wrong.",
    rubric="1 point each (2 situations, at most 2 points), e.g.: a distractor of similar colour "
    "(the back-projection lights up there too and the blob or its centre of mass jumps or is "
    "pulled between them); an occlusion (no pixels of the colour left, the blob vanishes or "
    "snaps to noise); a change of light (the hue/brightness model no longer matches, weak "
    "back-projection); blur or noise (smeared or speckled probabilities). The explanation, not "
    "just the name of the situation, earns the point.",
)

written(
    "04.why-shaping",
    question="Explain why potential-based shaping, F(s, s') = gamma Phi(s') - Phi(s), cannot "
    "change which policy is optimal, using what the shaped rewards add up to along an episode. "
    "Why would a bonus for simply being near the demonstration not have that guarantee?",
    rubric="1 point: the discounted sum of F along any episode telescopes to -Phi(s_0) (with "
    "Phi counted as 0 after a terminal step): every policy's return from s_0 changes by the same "
    "constant, so their order, and the optimal policy, stay the same. 1 point: a bonus that "
    "depends on the state alone does not telescope: a policy can collect it by staying near the "
    "demo (or looping) instead of finishing, so the optimum can move.",
)

written(
    "05.why-damped",
    question="The controller turns a wanted block velocity into joint rates with damped least "
    "squares instead of the Jacobian's inverse. What goes wrong with the plain inverse near a "
    "singular arm pose, and what does the damping give up in exchange?",
    rubric="1 point: near a singular pose (arm stretched out, links aligned) the Jacobian loses "
    "rank, its inverse has huge entries and asks for enormous joint rates for small block "
    "velocities (or does not exist). 1 point: the damping lambda bounds the joint rates, at the "
    "price of not following the wanted velocity exactly (a small error, largest near "
    "singularities).",
)

written(
    "06.why-evidence",
    question="Maximising the log evidence chose length scales for the puck's model without "
    "being told which inputs matter. Explain how its two terms, the data fit and the "
    "complexity penalty, together switch off an irrelevant input.",
    rubric="1 point: the data-fit term rewards explaining the targets, the complexity term "
    "-1/2 log|K + sigma_n^2 I| penalises flexible models that could explain many data sets. "
    "1 point: an input the targets do not depend on brings no gain in fit, while a short length "
    "scale on it makes the model more flexible (more complex); so the evidence grows as its "
    "length scale grows, until the kernel ignores that input (a very long length scale = "
    "switched off).",
)

written(
    "07.why-bimodal",
    question="Moment matching returns the exact mean and variance of the GP's prediction. "
    "Explain why the Gaussian it returns still misrepresents a bimodal prediction: what does it "
    "claim about the region between the two modes and about each mode's peak, and why is that "
    "a risk for long-term prediction?",
    rubric="1 point: a single Gaussian with the same mean and variance puts its peak at the "
    "mean, between the modes, where the true prediction has little mass, and spreads the mass "
    "of each sharp mode out: it underestimates how concentrated each outcome is (and how "
    "likely the states near each mode are). 1 point: propagated step after step, the next "
    "prediction starts from states that are rarely reached, and the cost is evaluated on a "
    "distribution unlike the real one, so the policy can be optimised for a situation that "
    "does not happen.",
)

written(
    "08.why-expected-cost",
    question="PILCO optimises the expected saturating cost over the predicted state "
    "distribution, not the cost at the predicted mean. Explain how the expectation makes an "
    "uncertain prediction attractive far from the target but costly near it, and why that "
    "helps a learner with little data.",
    rubric="1 point: far from the target the cost is flat at 1 for a sharp prediction; a wide "
    "prediction puts some mass near the target, so its expected cost is lower (uncertainty is "
    "rewarded, exploration). Near the target a sharp prediction sits in the cost's bowl, and "
    "spreading mass out raises the expected cost (certainty is rewarded, exploitation). 1 point: "
    "with little data the model is uncertain, and the expectation drives the policy towards "
    "trials that reach the target with some probability and then to certainty there, without "
    "a separate exploration rule.",
)

written(
    "09.why-tradeoff",
    question="What does the constrained cost trade off? Explain how raising the penalty weight "
    "iota changes the optimal path and what happens to the collision probability and to the "
    "cost of reaching the goal.",
    rubric="1 point: the goal term pulls the state towards the target, the penalty terms push "
    "it away from the obstacles; iota sets the exchange rate between the two. 1 point: a larger "
    "iota moves the optimum further from the obstacle (a detour or more caution, a longer or "
    "slower path, a higher goal cost or a lower chance of reaching it in time) and lowers the "
    "predicted collision probability; too large and the learner may not approach the goal at "
    "all.",
)

written(
    "10.why-two-learners",
    question="The capstone solves one task with a Q-table on a grid and with PILCO's policy on "
    "the continuous arm. Compare what each needs and what it costs: name one thing each method "
    "requires that the other does not, and explain why PILCO needs so little experience.",
    rubric="1 point: one difference each, e.g. Q-learning needs a discretised world (a grid, "
    "the table grows with the resolution) and many episodes (here guided by a demo), no model; "
    "PILCO needs a cost function and a learned model (a GP) of continuous dynamics, and much "
    "computation per trial. 1 point: PILCO is data-efficient because it learns a model with "
    "its uncertainty and plans many imagined trials through it (long-term prediction and "
    "analytic gradients), so each real trial is used for everything it can teach.",
)

written(
    "11.why-sin-cos",
    question="The swing-up's policy and model read sin theta and cos theta instead of the "
    "angle theta itself. Explain what goes wrong with the raw angle, and what a wide spread of "
    "theta does to the mean of sin theta.",
    rubric="1 point: the raw angle is discontinuous (theta and theta + 2 pi are the same "
    "pose but far apart as numbers; the wrap from pi to -pi is a jump), so a smooth GP or "
    "policy in theta treats the same pose as different states; sin and cos are continuous and "
    "periodic. 1 point: E[sin theta] = exp(-sigma^2 / 2) sin(mu): a wide spread pulls the mean "
    "towards 0 (samples on both sides cancel), so the predicted pair lies inside the unit "
    "circle, reflecting how uncertain the angle is.",
)
