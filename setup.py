"""Only what pyproject.toml cannot say: the repository's top-level ``configs/`` ships inside
the package as ``vd_env/configs`` (found by :mod:`vd_env.resources` in either place).

The wheel holds ``vd_env`` alone. ``baselines/`` (training and evaluation) stays in the
repository and runs from a clone (``python -m baselines.train ...`` from its root): a
top-level package named ``baselines`` would clash with OpenAI Baselines on PyPI."""

from setuptools import find_packages, setup

CONFIG_PACKAGES = ["vd_env.configs", "vd_env.configs.tasks", "vd_env.configs.train", "vd_env.configs.benchmark"]

setup(
    packages=find_packages(include=["vd_env", "vd_env.*"]) + CONFIG_PACKAGES,
    package_dir={name: name.replace("vd_env.configs", "configs").replace(".", "/") for name in CONFIG_PACKAGES},
)
