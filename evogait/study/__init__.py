"""The study: the grid of runs each claim needs, walking tests of stored runs, the statistics, the
claims' judges, the figures, ``make reproduce`` and the report. Imports every layer below it."""

from evogait import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "claims": ("claims_table",),
        "data": ("StudyData", "study_data"),
        "evaluation": ("evaluate_run", "walking_record"),
        "experiments": ("study_grid",),
        "pipeline": ("reproduce",),
        "report": ("build_report",),
        "scaling": ("measure_parallel",),
        "walking_figures": ("WalkingFigures",),
    },
)
