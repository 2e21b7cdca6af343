"""Collection: the learning environments need the ``rl`` extra.

Without gymnasium and pettingzoo, ``pytest`` skips ``packexplore/envs`` (its doctests) and
the environment tests skip themselves; under CI (``CI`` set, ``.ci/run`` installs the
extra) nothing is skipped, so a missing extra fails instead of passing unnoticed.
"""

import importlib.util
import os

RL_EXTRA = all(importlib.util.find_spec(name) is not None for name in ("gymnasium", "pettingzoo"))

collect_ignore_glob = [] if RL_EXTRA or os.environ.get("CI") else ["packexplore/envs/*"]
