"""The learner: a run's configuration (Table 3, Table 4), FastSAC, fitness episodes (Algorithm 2),
the reference update (Algorithm 1), the trainer (Algorithm 3), §4.7's agents. Imports gait, sim."""

from evogait import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "config": (
            "GROUPS",
            "PROFILES",
            "SETUP_VERSION",
            "Profile",
            "RunConfig",
            "UpdateSettings",
            "make_run_config",
        ),
        "fitness": ("FitnessEvaluator", "run_episode"),
        "model": ("base_reference", "make_model"),
        "parallel": ("train_agents",),
        "reference_update": ("ReferenceUpdater",),
        "sac": ("FastSAC",),
        "trainer": ("Trainer",),
        "training": ("train",),
    },
)
