"""The paper's reference gait: the Hopf CPG, Fig. 3's foot path φ, the RBFN of Eq. (7), Eq. (8)
and Eq. (9), Algorithm 1's reference generator and its optimisers. Imports sim and below."""

from evogait import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "cpg": ("HopfOscillator", "HopfParams"),
        "evolution": ("OPTIMIZERS", "EvolutionaryOptimizer", "make_optimizer"),
        "rbfn": ("RBFNetwork", "RBFNParams"),
        "reference": ("NUM_MARKER_PARAMETERS", "ReferenceConfig", "ReferenceGenerator"),
        "trajectory": ("TrajectoryParams", "initial_markers", "leg_fk", "leg_ik"),
    },
)
