"""evogait: a reproduction of behavior-evolution-inspired gait training for quadruped robots.

The Gymnasium id ``evogait/Quadruped-v0`` makes ``env.QuadrupedEnv``.
"""

import gymnasium

gymnasium.register(id="evogait/Quadruped-v0", entry_point="evogait.env:QuadrupedEnv")

__version__ = "0.1.0"
