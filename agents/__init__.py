"""Policies that act in the environment: the planner baseline, random, SB3-loaded."""
