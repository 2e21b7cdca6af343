"""Learning environments over the shielded pack (issue #17), in the ``rl`` extra.

* Gymnasium, one agent for the whole pack: ``gymnasium.make("packexplore.envs:packexplore/Pack-v0")``
  (the ``module:`` prefix imports this package, which registers the id);
* PettingZoo, one agent per robot: ``from packexplore.envs.pack_v0 import parallel_env``.

Observation, action, reward and the connectivity shield: ``packexplore/envs/shielded.py``
and ``planner/shield.py``.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "packexplore/Pack-v0"

if ENV_ID not in gymnasium.registry:  # importlib.reload must not register twice
    gymnasium.register(id=ENV_ID, entry_point="packexplore.envs.gym_env:make_env", disable_env_checker=False)
