"""What the paper reports, as data: its numbers (with section, figure or table) and its claims.

Each ``Claim`` names what is compared, on which runs, and the paper's value; ``kind`` selects
the one function of ``study.claims`` that judges every claim of that kind. The verdict rules
are stated in ``docs/claims.md``. Nothing here computes anything: change a claim here, and the
claims table, its tests and the report follow.
"""

from __future__ import annotations

from dataclasses import dataclass

TITLE = (
    "Behavior evolution-inspired approach to walking gait reinforcement training for quadruped "
    "robots"
)
"""The title of the paper reproduced."""
SOURCE = "School of Mechatronic Engineering and Automation, Shanghai University"
"""Where the paper comes from."""

# -- numbers ---------------------------------------------------------------------------------
OBSERVATION_GAIN = 0.67
"""§4.2: group 1's average reward on flat ground is "about 67 %" above group 0's."""
REFERENCE_GAIN = 1.47
"""§4.3: group 2's average reward on flat ground is "about 147 %" above group 1's."""
TABLE5_REWARDS = {"sac": 559.15, "ddpg": 291.6, "td3": 7.11}
"""Table 5: average reward of group 2 on flat ground per learner."""
AVERAGE_SPEEDS_M_S = {0.5: 0.59, 1.5: 1.64, 2.5: 2.49}
"""§4.6, Fig. 6(c): average speed after training at each desired speed [m/s]."""
WALKING_WINDOW_S = 6.0
"""§4.6, Fig. 6, Fig. 7, Fig. 8, Fig. 9: walking is measured over 6 s (300 steps) from the
standing pose."""
PARALLEL_AGENTS = 10
PARALLEL_WALL_TIME_H = {
    "flat": (8 + 35 / 60, 4 + 26 / 60),
    "upslope_downstairs": (9 + 52 / 60, 4 + 19 / 60),
}
"""§4.7: training wall time in hours, one process vs ``PARALLEL_AGENTS`` agents (i9-10900X)."""
FIG11_STEPS = 200_000
"""Fig. 11: the reward constituents are taken from the first 200,000 training steps."""

FIG5_TERRAINS = (
    "flat",
    "slope_15",
    "slope_20",
    "up_downslope",
    "up_downstairs",
    "upslope_downstairs",
    "upstairs_downslope",
)
"""The terrains of Fig. 5(a): basic slopes and the combined terrains of Fig. 4(b)."""
COMPLEX_TERRAINS = tuple(t for t in FIG5_TERRAINS if t != "flat")
UPSTAIRS_TERRAINS = ("up_downstairs", "upstairs_downslope")
"""The Fig. 5 terrains with an ascent of stairs (Fig. 8 and Fig. 9: "going up the stairs")."""

CLAIM_KINDS = (
    "reward_gain",
    "success",
    "fails_where_ga_succeeds",
    "fitness_gain",
    "success_count_gain",
    "speed_tracking",
    "speed_trend",
    "push_stability",
    "walks_through",
    "costliest_terrain",
    "algorithm_order",
    "parallel_speedup",
    "reward_constituents",
)
"""The kinds of claim; ``study.claims.JUDGES`` holds one judging function per kind."""


RESULT_SECTIONS = {
    "§4.2": (
        "Observation dimension",
        "Does the 49-D observation (foot positions and contacts added) train better than the "
        "37-D one, both on a fixed reference gait?",
    ),
    "§4.3": (
        "Reference optimisation",
        "Does the reference gait improved by the genetic algorithm (group 2) beat the fixed "
        "reference (group 1), on flat ground and on every terrain?",
    ),
    "§4.4": (
        "Update rules",
        "Is the genetic algorithm a better way to update the reference than uniform (group 3) "
        "or normal (group 4) random updates?",
    ),
    "§4.5": (
        "Training success rate",
        "With the 37-D observation, does the genetic algorithm (group 5) succeed on more "
        "terrains than the fixed reference (group 0)?",
    ),
    "§4.6": (
        "Walking performance",
        "Speed tracking, power and stability as speed rises and under pushes, the walk over "
        "the upslope-downstairs terrain, and which terrain costs most.",
    ),
    "§4.7": (
        "Parallel training",
        "Do ten agents sharing one replay buffer halve the training's wall time?",
    ),
    "§5": (
        "Reward constituents and Table 5",
        "Which reward terms dominate early and late (Fig. 11), reference against observation "
        "size (Fig. 5(e)), and SAC against DDPG and TD3 inside the framework (Table 5).",
    ),
}
"""The paper's results sections: section → (title, the question its claims answer)."""


def section_of(where: str) -> str:
    """The section a claim's ``where`` names first ("§4.3, §6, Fig. 5(c)" → "§4.3")."""
    return where.split(",")[0].strip()


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and what tests it."""

    key: str
    """Short stable name (tests and links use it)."""
    text: str
    """The claim in one line."""
    where: str
    """Section, figure or table of the paper."""
    paper: str
    """The paper's value or wording."""
    kind: str
    """One of ``CLAIM_KINDS``."""
    groups: tuple[int, ...] = (2,)
    """Table 3 groups compared: (new, old) for gains, the group judged otherwise."""
    terrains: tuple[str, ...] = ("flat",)
    """Terrains the claim is judged on (each a part of the verdict)."""
    paper_gain: float | None = None
    """Relative gain the paper reports ((new − old)/old), for ``reward_gain``."""
    succeeds: bool = True
    """For ``success``: whether the paper says the group succeeds (True) or fails (False)."""
    measure: str = ""
    """For ``speed_trend``: the walking measure that rises with speed."""
    shown_in: tuple[str, ...] = ()
    """Store files that show it; ``{profile}`` is replaced by the table's profile."""
    rests_on: tuple[int, ...] = ()
    """Rows of ``docs/interpretations.md`` its verdict depends on: the study's readings of what
    the paper leaves open (the measure compared, what "success" means, the set-up)."""

    @property
    def section(self) -> str:
        """The results section of the paper it belongs to, a key of ``RESULT_SECTIONS``."""
        return section_of(self.where)

    def __post_init__(self) -> None:
        if self.section not in RESULT_SECTIONS:
            raise ValueError(
                f"claim {self.key}: {self.where!r} names no section of {list(RESULT_SECTIONS)}"
            )
        if self.kind not in CLAIM_KINDS:
            raise ValueError(f"claim {self.key}: unknown kind {self.kind!r}; one of {CLAIM_KINDS}")
        unknown = set(self.terrains) - set(FIG5_TERRAINS)
        if unknown:
            raise ValueError(f"claim {self.key}: unknown terrains {sorted(unknown)}")


_FIG5 = "notebooks/05_training_rewards_{profile}.ipynb"
_FIG6 = "notebooks/06_walking_performance_{profile}.ipynb"
_FIG8 = "notebooks/08_terrain_power_wsm_{profile}.ipynb"
_UPDATE_RULES = (("uniform", 3, 29), ("normal", 4, 30))
"""§4.4's random update rules: name, group, and the row of docs/interpretations.md on it."""

CLAIMS: tuple[Claim, ...] = (
    Claim(
        "observation_gain_flat",
        "49-D observation beats 37-D on flat ground (group 1 vs 0)",
        "§4.2, Fig. 5(b)",
        "+67 % average reward",
        "reward_gain",
        groups=(1, 0),
        paper_gain=OBSERVATION_GAIN,
        rests_on=(8, 38, 40),
        shown_in=("figures/fig5b_{profile}.png", _FIG5),
    ),
    Claim(
        "group0_walks_on_flat",
        "Group 0 achieves the training goal on flat ground",
        "§4.2, Fig. 5(b)",
        "succeeds on flat",
        "success",
        groups=(0,),
        rests_on=(8, 39),
        shown_in=("figures/fig5b_{profile}.png", _FIG5),
    ),
    Claim(
        "group0_fails_complex",
        "Group 0 fails on every terrain but flat",
        "§4.2, Fig. 5(b)",
        "achieves the goal only on horizontal ground",
        "success",
        groups=(0,),
        terrains=COMPLEX_TERRAINS,
        succeeds=False,
        rests_on=(8, 15, 19, 39),
        shown_in=("figures/fig5b_{profile}.png", _FIG5),
    ),
    Claim(
        "observation_gain_slope15",
        "Group 1 beats group 0 on the 15° slope",
        "§4.2, Fig. 5(b)",
        "higher reward on 15° slope",
        "reward_gain",
        groups=(1, 0),
        terrains=("slope_15",),
        rests_on=(8, 19, 38),
        shown_in=("figures/fig5b_{profile}.png", _FIG5),
    ),
    Claim(
        "reference_gain_flat",
        "GA-optimized reference beats a fixed one on flat (group 2 vs 1)",
        "§4.3, Fig. 5(c)",
        "+147 % average reward",
        "reward_gain",
        groups=(2, 1),
        paper_gain=REFERENCE_GAIN,
        rests_on=(28, 31, 38, 48, 49),
        shown_in=("figures/fig5c_{profile}.png", _FIG5),
    ),
    Claim(
        "reference_gain_everywhere",
        "Group 2 beats group 1 on every terrain",
        "§4.3, Fig. 5(c)",
        "higher rewards on every terrain",
        "reward_gain",
        groups=(2, 1),
        terrains=FIG5_TERRAINS,
        rests_on=(18, 19, 28, 38, 48, 59),
        shown_in=("figures/fig5c_{profile}.png", _FIG5),
    ),
    Claim(
        "group2_succeeds_complex",
        "Group 2 succeeds on every complex terrain",
        "§4.3, §6, Fig. 5(c)",
        "successful on all other terrains",
        "success",
        groups=(2,),
        terrains=COMPLEX_TERRAINS,
        rests_on=(15, 18, 19, 39, 59),
        shown_in=(
            "figures/fig5c_{profile}.png",
            "figures/riser_reach_{profile}.png",
            "figures/swing_lift_{profile}.png",
            _FIG5,
            _FIG8,
        ),
    ),
    *(
        Claim(
            f"{rule}_succeeds_flat",
            f"{rule.capitalize()} updates (group {group}) succeed on flat ground",
            "§4.4, Fig. 5(f)",
            "each update method explored the correct policy on flat",
            "success",
            groups=(group,),
            rests_on=(row, 39),
            shown_in=("figures/fig5f_{profile}.png", _FIG5),
        )
        for rule, group, row in _UPDATE_RULES
    ),
    *(
        Claim(
            f"ga_fitness_vs_{rule}",
            f"The GA reaches a higher fitness than {rule} updates (group 2 vs {group})",
            "§4.4, Fig. 5(f)",
            "higher fitness; more obvious on up-downslope",
            "fitness_gain",
            groups=(2, group),
            terrains=("flat", "up_downslope"),
            rests_on=(row, 33, 52),
            shown_in=(_FIG5,),
        )
        for rule, group, row in _UPDATE_RULES
    ),
    *(
        Claim(
            f"{rule}_fails_up_downslope",
            f"{rule.capitalize()} updates (group {group}) fail on up-downslope, where the GA "
            "succeeds",
            "§4.4, Fig. 5(f)",
            "groups 3 and 4 fail; group 2 completes the task",
            "fails_where_ga_succeeds",
            groups=(group, 2),
            terrains=("up_downslope",),
            rests_on=(row, 39),
            shown_in=("figures/fig5f_{profile}.png", _FIG5),
        )
        for rule, group, row in _UPDATE_RULES
    ),
    Claim(
        "ga_helps_37d",
        "With the GA, the 37-D observation succeeds on more terrains (group 5 vs 0)",
        "§4.5, Fig. 5(d)",
        "training success rate significantly higher",
        "success_count_gain",
        groups=(5, 0),
        terrains=FIG5_TERRAINS,
        rests_on=(39, 51, 59),
        shown_in=("figures/fig5d_{profile}.png", _FIG5),
    ),
    Claim(
        "reference_beats_dimension",
        "Optimizing the reference helps more than a larger observation (group 5 vs 1)",
        "§5, Fig. 5(e)",
        "more effective in adapting to various terrain",
        "success_count_gain",
        groups=(5, 1),
        terrains=FIG5_TERRAINS,
        rests_on=(39, 51, 59),
        shown_in=("figures/fig5e_{profile}.png", _FIG5),
    ),
    Claim(
        "speed_tracking",
        "Average speed after training at 0.5 / 1.5 / 2.5 m/s",
        "§4.6, Fig. 6(c)",
        "0.59 / 1.64 / 2.49 m/s",
        "speed_tracking",
        rests_on=(41, 44),
        shown_in=("figures/fig6c_flat_{profile}.png", _FIG6),
    ),
    Claim(
        "power_rises_with_speed",
        "Power rises with speed",
        "§4.6, Fig. 6(f)",
        "rises",
        "speed_trend",
        measure="mean_power_w",
        rests_on=(41, 43),
        shown_in=("figures/fig6f_flat_{profile}.png", _FIG6),
    ),
    Claim(
        "wsm_rises_with_speed",
        "Stability falls with speed (WSM rises)",
        "§4.6, Fig. 6(g)",
        "rises",
        "speed_trend",
        measure="mean_wsm_m",
        rests_on=(41, 42),
        shown_in=("figures/fig6g_flat_{profile}.png", _FIG6),
    ),
    Claim(
        "pushes_stabler",
        "Training with pushes gives a smaller WSM under pushes at similar power",
        "§4.6, Fig. 6(f)-(h)",
        "better stability, power nearly unchanged",
        "push_stability",
        rests_on=(17, 42, 43, 46),
        shown_in=("figures/fig6g_flat_{profile}.png", _FIG6),
    ),
    Claim(
        "walks_upslope_downstairs",
        "Group 2 walks up the slope and down the stairs without falling",
        "§4.6, Figs. 6(i)-(n), 7",
        "stable rhythmic walking on the combined terrain",
        "walks_through",
        terrains=("upslope_downstairs",),
        rests_on=(15, 18, 50, 53),
        shown_in=("figures/fig7_upslope_downstairs_{profile}.png", _FIG6),
    ),
    Claim(
        "upstairs_costliest",
        "Upstairs is the costliest terrain (power and WSM)",
        "§4.6, Fig. 8 and Fig. 9",
        "power and WSM largest going upstairs",
        "costliest_terrain",
        terrains=FIG5_TERRAINS,
        rests_on=(42, 43, 47, 50, 59),
        shown_in=(
            "figures/fig8_terrain_power_{profile}.png",
            "figures/fig9_terrain_wsm_{profile}.png",
            _FIG8,
        ),
    ),
    Claim(
        "algorithm_order",
        "SAC > DDPG > TD3 inside the framework",
        "§5, Table 5",
        "559.15 > 291.6 > 7.11",
        "algorithm_order",
        rests_on=(37, 38),
        shown_in=("tables/table5_{profile}.md", "notebooks/12_table5_algorithms_{profile}.ipynb"),
    ),
    Claim(
        "parallel_halves_time",
        "10 parallel agents halve the wall time",
        "§4.7, Fig. 10",
        "flat 8h35m → 4h26m; upslope-downstairs 9h52m → 4h19m",
        "parallel_speedup",
        terrains=("flat", "upslope_downstairs"),
        rests_on=(54, 55, 56, 57),
        shown_in=(
            "figures/fig10_parallel_{profile}.png",
            "notebooks/13_parallel_training_{profile}.ipynb",
        ),
    ),
    Claim(
        "reward_constituents",
        "Reward constituents: R_u dominates early, R_v and R_b after convergence",
        "§5, Fig. 11",
        "R_u early; R_v, R_b late",
        "reward_constituents",
        terrains=("flat", "upslope_downstairs"),
        rests_on=(10, 11, 12, 13, 14, 58),
        shown_in=(
            "figures/fig11_{profile}.png",
            "notebooks/11_reward_constituents_{profile}.ipynb",
        ),
    ),
)
"""Every claim of the paper that the study tests, in the paper's order."""


def claim(key: str) -> Claim:
    """The claim called ``key``; a ``KeyError`` lists the valid keys."""
    for c in CLAIMS:
        if c.key == key:
            return c
    raise KeyError(f"no claim {key!r}; claims: {[c.key for c in CLAIMS]}")
