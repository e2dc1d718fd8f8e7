"""The one typed schema of ``params.yaml``.

Every field carries its unit in its name or its description. Unknown keys, wrong types and
out-of-range values are errors; :func:`load_params` names the offending key and the file it came
from. Sections are owned by the subsystem named in their docstring; stages read slices of it.

The schema is split by subsystem (``world_sim``, ``nav``, ``data_stages``, ``training``,
``evaluation``), gathered in :class:`~bcnav_pipeline.config.params.Params`; ``loading`` reads
the files. Import names from here.
"""

from bcnav_pipeline.config.base import ParamsError
from bcnav_pipeline.config.dotted import get_dotted
from bcnav_pipeline.config.params import EXECUTION_KEYS, Params, result_keys, result_params
from bcnav_pipeline.config.world_sim import (
    SuiteParams,
    RobotParams,
    LidarParams,
    SemanticParams,
    DynamicParams,
    SimParams,
    FeatureParams,
    ActionParams,
)
from bcnav_pipeline.config.nav import (
    CostmapParams,
    LocalPlannerParams,
    GlobalPlannerParams,
    NavParams,
)
from bcnav_pipeline.config.data_stages import (
    GenerateParams,
    ScriptedHumanParams,
    IngestParams,
    SegmentParams,
    AugmentParams,
)
from bcnav_pipeline.config.training import TrainPhaseParams, TrainParams
from bcnav_pipeline.config.evaluation import EvaluateParams, ParallelParams, ReportParams, StudyParams
from bcnav_pipeline.config.loading import default_params_yaml, load_params, parse_override

__all__ = [
    "ParamsError",
    "SuiteParams",
    "RobotParams",
    "LidarParams",
    "SemanticParams",
    "DynamicParams",
    "SimParams",
    "FeatureParams",
    "ActionParams",
    "CostmapParams",
    "LocalPlannerParams",
    "GlobalPlannerParams",
    "NavParams",
    "GenerateParams",
    "ScriptedHumanParams",
    "IngestParams",
    "SegmentParams",
    "AugmentParams",
    "TrainPhaseParams",
    "TrainParams",
    "EvaluateParams",
    "ParallelParams",
    "ReportParams",
    "StudyParams",
    "Params",
    "EXECUTION_KEYS",
    "result_keys",
    "result_params",
    "get_dotted",
    "load_params",
    "parse_override",
    "default_params_yaml",
]
