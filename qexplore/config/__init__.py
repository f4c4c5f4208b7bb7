"""The typed config tree of a run, its presets and overrides, and the settings of stage 1.

Nothing here imports torch: a config, a preset or a command line is checked in well under a
second, before any work starts.

Examples:
    >>> from qexplore.config import load_config
    >>> config, name = load_config("paper", ["optim.lr=1e-4"])
    >>> name, config.optim.lr, config.buffer.size
    ('paper', 0.0001, 5000)
"""

from qexplore.config.collection import BACKENDS, CollectorSection, ExplorationSection, RaySection
from qexplore.config.env import EnvSection
from qexplore.config.evaluation import KEPT_WEIGHTS, EvalSection
from qexplore.config.learning import (
    LOSS_FUNCTIONS,
    OPTIMIZERS,
    TARGET_UPDATES,
    BufferSection,
    LossSection,
    OptimSection,
)
from qexplore.config.loading import (
    PRESET_DIR,
    config_changes,
    config_values,
    dotted,
    dump_config,
    load_config,
    load_run_config,
    preset_names,
    with_run_map,
)
from qexplore.config.logger import LOGGERS, WANDB_MODES, LoggerSection
from qexplore.config.model import MODEL_KINDS, ModelSection, check_mirrorable, mirror_refusal
from qexplore.config.pretraining import CollectConfig, PretrainConfig, PretrainPlan, pretrain_plan
from qexplore.config.run import TrainConfig

__all__ = [
    "BACKENDS",
    "KEPT_WEIGHTS",
    "LOGGERS",
    "LOSS_FUNCTIONS",
    "MODEL_KINDS",
    "OPTIMIZERS",
    "PRESET_DIR",
    "TARGET_UPDATES",
    "WANDB_MODES",
    "BufferSection",
    "CollectConfig",
    "CollectorSection",
    "EnvSection",
    "EvalSection",
    "ExplorationSection",
    "LoggerSection",
    "LossSection",
    "ModelSection",
    "OptimSection",
    "PretrainConfig",
    "PretrainPlan",
    "RaySection",
    "TrainConfig",
    "check_mirrorable",
    "config_changes",
    "config_values",
    "dotted",
    "dump_config",
    "load_config",
    "load_run_config",
    "mirror_refusal",
    "preset_names",
    "pretrain_plan",
    "with_run_map",
]
