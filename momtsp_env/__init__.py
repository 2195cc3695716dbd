"""momtsp_env: the MOMTSP core shared by every solver.

Instances and datasets, TSPLIB loading, the objectives (f1 total length, f2 makespan), the
PettingZoo AEC environment with vector rewards, scalarisation wrappers, the replay scorer and the
one hypervolume module. Pure numpy; knows nothing of solvers.
"""

from pathlib import Path as _Path

#: the release, from one place: the VERSION file beside this module (setup.cfg and ``momtsp --version`` read it)
__version__ = _Path(__file__).with_name("VERSION").read_text().strip()

from .aec import env, raw_env  # noqa: E402
from .datasets import STANDARD_DATASETS, dataset, generate_dataset, load_dataset, open_npz, save_dataset
from .hv import (
    PAPER_CONFIGS,
    REFERENCE_POINTS,
    TIE_RTOL,
    clearly_dominated,
    extended_reference_point,
    gap,
    hypervolume,
    mean_normalized_hv,
    non_dominated,
    normalized_hv,
    pareto_front,
    reference_point,
    standard_reference_point,
    tied,
)
from .instance import Instance, uniform
from .objectives import evaluate, route_lengths
from .parallel import parallel_env, parallel_raw_env
from . import momtsp_v0  # noqa: E402  (the versioned entry point)
from .playback import replay, replay_many
from .routes import check_routes, giant_tour, routes_from_giant_tour
from .sites import Site, load_site
from .situation import Residual, Situation, residual_of
from .events import Failure, NewTargets, drive, situation_after
from .spaces import MASK_LOCATIONS, ObservationFormat, observation_layout, state_layout
from .scalarization import normalize_preference, pick, tchebycheff, uniform_preferences, weighted_sum
from .tsplib import TABLE_III, load_tsplib, tsplib_instance
from .wrappers import ParallelTchebycheffReward, ParallelWeightedSumReward, TchebycheffReward, WeightedSumReward

__all__ = [
    "__version__",
    "Instance",
    "uniform",
    "STANDARD_DATASETS",
    "dataset",
    "generate_dataset",
    "load_dataset",
    "save_dataset",
    "open_npz",
    "evaluate",
    "route_lengths",
    "check_routes",
    "giant_tour",
    "routes_from_giant_tour",
    "env",
    "raw_env",
    "observation_layout",
    "state_layout",
    "replay",
    "replay_many",
    "TchebycheffReward",
    "WeightedSumReward",
    "parallel_env",
    "parallel_raw_env",
    "ParallelTchebycheffReward",
    "ParallelWeightedSumReward",
    "normalize_preference",
    "uniform_preferences",
    "tchebycheff",
    "pick",
    "weighted_sum",
    "REFERENCE_POINTS",
    "PAPER_CONFIGS",
    "extended_reference_point",
    "clearly_dominated",
    "hypervolume",
    "normalized_hv",
    "mean_normalized_hv",
    "non_dominated",
    "tied",
    "TIE_RTOL",
    "pareto_front",
    "gap",
    "reference_point",
    "standard_reference_point",
    "TABLE_III",
    "load_tsplib",
    "tsplib_instance",
    "Site",
    "load_site",
    "Situation",
    "Residual",
    "residual_of",
    "Failure",
    "NewTargets",
    "drive",
    "situation_after",
    "momtsp_v0",
    "MASK_LOCATIONS",
    "ObservationFormat",
]
