"""The off-policy natural actor-critic project, from Python.

- :class:`offnac.CrankCourseEnv`: the crank course of the paper's section 4 as a Gymnasium
  environment, registered as ``OffNac/CrankCourse-v0`` (start states of experiments 4.1-4.2)
  and ``OffNac/CrankCourseTwoSections-v0`` (the two start sections of experiment 4.3, Table 4);
  :class:`offnac.CrankCourseVectorEnv` is its native vector form (``gymnasium.make_vec``).
- :class:`offnac.FlatCpgPolicy` and :class:`offnac.HierarchicalCpgPolicy`: the paper's CPG
  impulse policies (eq. 28-33), mapping an observation to action probabilities, with the
  published parameters :data:`THETA_BEFORE` and :data:`THETA_AFTER`.
- :mod:`offnac.critics`: off-policy LSTDQ(lambda) (Algorithm 1), off-policy LSTD-Q(lambda)
  (section 2.4) and the Sherman-Morrison recursive form (Appendix D) on numpy arrays.

Example::

    import gymnasium as gym
    import numpy as np
    import offnac

    env = gym.make("offnac:OffNac/CrankCourse-v0", max_episode_steps=20_000)
    policy = offnac.FlatCpgPolicy(offnac.THETA_AFTER)
    rng = np.random.default_rng(2)
    obs, info = env.reset(seed=1)
    terminated = truncated = False
    while not (info["passes"] or terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy.sample(obs, rng))
"""

import os as _os

try:
    from . import _native
except ImportError as _error:
    # Python puts the current directory first on sys.path, so from inside python/ the
    # source tree python/offnac shadows the installed package; it has no compiled _native.
    _here = _os.path.dirname(_os.path.abspath(__file__))
    raise ImportError(
        f"offnac's compiled extension offnac._native was not found in {_here}. If that is the "
        "repository's source tree (python/offnac), it shadows the installed package because "
        "Python looks in the current directory first: run Python from another directory (the "
        "repository root, say), or build the extension into the source tree with "
        "`maturin develop --release -m python/pyproject.toml`. Otherwise install the package "
        "with `pip install ./python`."
    ) from _error

from gymnasium.envs.registration import register, registry

from . import agents, critics
from ._native import __version__
from .envs import D_MAX, OBSERVATION_DIM, CrankCourseEnv, CrankCourseVectorEnv, CrankCoursePaperEnv
from .policies import THETA_AFTER, THETA_BEFORE, FlatCpgPolicy, HierarchicalCpgPolicy

__all__ = [
    "D_MAX",
    "OBSERVATION_DIM",
    "THETA_AFTER",
    "THETA_BEFORE",
    "CrankCourseEnv",
    "CrankCourseVectorEnv",
    "CrankCoursePaperEnv",
    "FlatCpgPolicy",
    "HierarchicalCpgPolicy",
    "ENV_IDS",
    "__version__",
    "agents",
    "critics",
]

#: The registered environment ids and their start distributions.
ENV_IDS = {
    "OffNac/CrankCourse-v0": "first_straight",
    "OffNac/CrankCourseTwoSections-v0": "two_sections",
}

for _env_id, _start in ENV_IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="offnac.envs:CrankCourseEnv",
            vector_entry_point="offnac.envs:CrankCourseVectorEnv",
            # The paper's 3000-step episodes, as Gymnasium's TimeLimit.
            max_episode_steps=3000,
            kwargs={"start": _start},
        )

# The paper's episode protocol: 3000-step episodes that the task itself truncates, continued
# with reset(options={"continue": True}); no Gymnasium time limit.
if "OffNac/CrankCoursePaper-v0" not in registry:
    register(
        id="OffNac/CrankCoursePaper-v0",
        entry_point="offnac.envs:CrankCoursePaperEnv",
        max_episode_steps=None,
        kwargs={"experiment": "table1"},
    )

# The course with a learning signal for a standard agent: the first pass of the paper's
# learned policy comes after about 13,000 steps, so one episode runs for 20,000 steps (a wall
# contact still ends it with reward -1) and gives +1 per pass.
if "OffNac/CrankCourseLong-v0" not in registry:
    register(
        id="OffNac/CrankCourseLong-v0",
        entry_point="offnac.envs:CrankCourseEnv",
        vector_entry_point="offnac.envs:CrankCourseVectorEnv",
        max_episode_steps=20_000,
        kwargs={"start": "first_straight", "pass_reward": 1.0},
    )
