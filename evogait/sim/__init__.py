"""The simulation: the GO1 body of Table 2, Fig. 4's terrains, Table 1's rewards, the Gymnasium
environment of §3 (Eq. (10), Eq. (11)) and the measures of §4.6 (Eq. (12)). Imports the bottom."""

from evogait import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "env": ("EnvConfig", "QuadrupedEnv", "StandingReference", "make_env"),
        "measures": ("power_w", "walking_measures", "wide_stability_margin_m"),
        "rewards": ("RewardShape", "RewardWeights", "weighted_reward_terms"),
        "robot": ("A1", "GO1", "RobotSpec", "get_robot"),
        "terrain": ("CATALOGUE", "H_READINGS", "Terrain", "get_terrain", "shaped_by_h"),
    },
)
