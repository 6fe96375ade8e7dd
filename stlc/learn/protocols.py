"""Named learning protocols: the authors' scripts step for step, and stlc's own.

`authors` is what the MATLAB scripts behind the paper's Table I run (`code/tasks/task*.m` and
`code/learning/*.m` of the authors' repository; docs/paper-notes.md has the details):

- tau = hrz(phi) + delta, the episode starts at s0 s0 ... s0 and runs T + h = H + hrz(phi)
  actions (14 for reachability, 15 for patrolling);
- before each episode eps = max((1 - 1e-4) eps, 0.1), starting from MATLAB's eps = 2.2e-16, so
  epsilon is 0.1 throughout, and alpha = max(0.999 alpha, 1e-4), starting from 0.95;
  gamma = 0.9999;
- an action: draw u; if u > eps, greedy with ties broken uniformly at random; else uniformly
  among the actions whose Q is exactly 0, or among all 9 if there are none;
- the reward of entering s_tau' is the scripts' per-task constant form (stlc.mdp.rewards) of
  rb = min_d sat (sat in {-1, +1}) or rho_d = min_d rho, d = 0..delta;
- the update q(a) += alpha (r + gamma max Q(s_tau') - q(a)) at every step, the last included;
- a state becomes a key of the table when it is queried (s_tau and s_tau' alike); "#Q entries"
  is the number of keys;
- evaluation: rollouts of T + h steps, greedy with random ties (uniform where unseen).

`normalized` is stlc's own variant of the paper's protocol: the paper's reward definitions (rb
in {0, 1}) shifted into [-1, 1], episodes of hrz(Phi) - 1 actions, no bootstrapping past the
last one, first-best ties.

`long` is for the time-indexed states (the exact product state above all): 10^6 episodes without
discounting, and in the product state at least 40 per product state the exact optimum reaches (a
5 x 5 delivery task has 31 593: 10^6 episodes reach 0.98 of the optimum; on 6 x 6 and 7 x 7
grids 10^6 reach 0.23 and -0.02 of it, 40 per state 0.98 and more); visit-count learning rates
(1 + n(s, a))^-0.7, which average the noise of the slip away where a per-episode schedule leaves
a floor of it; each episode's updates applied from its end back to its start, so a terminal
reward reaches the first state at once; optimistic initial values, so that the greedy choices
themselves try what has not been tried: a product state's Q starts at the terminal reward of its
best case (the best value of phi's windows reachable in the graph from it,
stlc.mdp.quotient.best_case; no probability is read), which finds a sparse terminal reward
that undirected exploration misses (on a 5 x 5 delivery task, 200 000 uniformly exploring
episodes never once satisfied the spec); and a constant epsilon = 0.1, which corrects estimates
that noise pushed below the others (with epsilon = 0 optimism alone locks such actions out:
0.86-0.92 of the optimum on the delivery task against 0.97-0.99). The learned policy is greedy,
so exploring costs only samples.

`cfer` is `long` with counterfactual updates, stlc's own counterfactual learner on the exact
product state (the follow-up's CFER, docs/cfer.md, generates experiences over flag values; on
the product state they are exact): after each episode every world step (node, action, next node)
is replayed for every other machine state (window class, M) seen at the same (k, node), whose
move the machine fixes. An episode costs about ten times `long`'s, so it runs a tenth of the
episodes: 10^5, and at least 4 per product state the optimum reaches.

`decay` is a plain epsilon-greedy whose epsilon decays from 1 to its floor at 80 % of the run.
"""

from __future__ import annotations

from dataclasses import replace

from stlc.learn.config import QLearningConfig

#: MATLAB's built-in `eps`, the value the scripts' never-initialised epsilon starts from.
MATLAB_EPS = 2.220446049250313e-16

_LONG = QLearningConfig(
    episodes=1_000_000,
    episodes_per_state=40.0,
    alpha_visits_power=0.7,
    gamma=1.0,
    epsilon=0.1,
    explore="uniform",
    backward=True,
    optimistic=True,
)

PROTOCOLS: dict[str, QLearningConfig] = {
    "authors": QLearningConfig(
        episodes=10_000,
        episode_length="T+h",
        rewards="authors",
        alpha0=0.95,
        alpha_decay=0.999,
        alpha_min=1e-4,
        gamma=0.9999,
        epsilon=MATLAB_EPS,
        epsilon_decay=1 - 1e-4,
        epsilon_min=0.1,
        decay_before=True,
        explore="untried-first",
        ties="random",
        bootstrap_last=True,
    ),
    "normalized": QLearningConfig(),
    "long": _LONG,
    # `long` with counterfactual updates, a tenth of its episodes (an episode costs about ten)
    "cfer": replace(_LONG, episodes=100_000, episodes_per_state=4.0, counterfactual=True),
    "decay": QLearningConfig(
        epsilon=1.0, epsilon_min=0.05, epsilon_floor_at=0.8, explore="uniform"
    ),
}
