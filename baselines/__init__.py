"""Baselines for vd-env: the analytic virtual-dynamics expert, RL agents, imitation.

Empty until the environment lands (see the project's issues): the planner is the
foundation the expert and the learned residual policies stand on.
"""
