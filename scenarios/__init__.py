"""The named scenarios (``packexplore run paper-dense``), shipped with the package.

The TOML files live in the repository's top-level ``scenarios/`` folder; pyproject.toml
installs that folder as the package ``sim.scenarios`` so that a wheel carries them and
:mod:`sim.scenario` finds them through :mod:`importlib.resources`.
"""
