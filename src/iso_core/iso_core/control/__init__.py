"""H2/LQG control toolkit (SPEC section 7; ARCHITECTURE section 1): shaping filters, augmented design
plant, continuous design and discrete implementation, closed-loop analysis, per-sample estimator and
commander steps, controller artifacts. Pure Python (numpy, scipy, python-control); never rclpy."""

from __future__ import annotations

from iso_core.control.analysis import (
    SIX_STORY_EVALUATION,
    TWO_STORY_EVALUATION,
    AnalysisReport,
    ClosedLoop,
    LoopResponse,
    StabilityMargins,
    analyze_controller,
    closed_loop,
    db,
    loop_response,
    rms_responses,
    stability_margins,
    uncontrolled_loop,
)
from iso_core.control.artifact import (
    content_hash,
    controller_from_dict,
    controller_to_dict,
    load_artifact,
    save_artifact,
    validate_against_channels,
)
from iso_core.control.augment import DesignPlant, augment_plant
from iso_core.control.commander import MODES, CommanderStep
from iso_core.control.errors import ArtifactError, ControlDesignError
from iso_core.control.h2lqg import (
    DEFAULT_STROKE_LIMIT_M,
    DesignWeights,
    H2LQGController,
    design_h2lqg,
    discrete_kalman_gain,
    discrete_lqr_gain,
    kalman_gain,
    lqr_gain,
    sampled_data_weights,
    weight_matrix,
    zoh,
)
from iso_core.control.kalman import KalmanStep, OffsetEstimator
from iso_core.control.shaping import ButterworthFilter, KanaiTajimi, OutputFilter

__all__ = [
    "DEFAULT_STROKE_LIMIT_M",
    "MODES",
    "SIX_STORY_EVALUATION",
    "TWO_STORY_EVALUATION",
    "AnalysisReport",
    "ArtifactError",
    "ButterworthFilter",
    "ClosedLoop",
    "CommanderStep",
    "ControlDesignError",
    "DesignPlant",
    "DesignWeights",
    "H2LQGController",
    "KalmanStep",
    "KanaiTajimi",
    "LoopResponse",
    "OffsetEstimator",
    "OutputFilter",
    "StabilityMargins",
    "analyze_controller",
    "augment_plant",
    "closed_loop",
    "content_hash",
    "controller_from_dict",
    "controller_to_dict",
    "db",
    "design_h2lqg",
    "discrete_kalman_gain",
    "discrete_lqr_gain",
    "kalman_gain",
    "load_artifact",
    "loop_response",
    "lqr_gain",
    "rms_responses",
    "sampled_data_weights",
    "save_artifact",
    "stability_margins",
    "uncontrolled_loop",
    "validate_against_channels",
    "weight_matrix",
    "zoh",
]
