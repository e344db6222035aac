"""Swarm Lab: an interactive swarm-robotics laboratory (import name ``app``)."""

__version__ = "0.1.0"
