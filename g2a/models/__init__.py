"""Models: DeepLabV3+ builder and weights loading (build), tensor-only checkpoints (checkpoint)."""

from g2a.models.build import (
    DEFAULT_ENCODER,
    WeightsReport,
    build_model,
    forward_padded,
    load_weights,
    required_multiple,
)
from g2a.models.checkpoint import (
    check_compatible,
    checkpoint_provenance,
    load_checkpoint,
    load_trained_state,
    read_weights_file,
    save_checkpoint,
)

__all__ = [
    "DEFAULT_ENCODER",
    "WeightsReport",
    "build_model",
    "check_compatible",
    "checkpoint_provenance",
    "forward_padded",
    "load_checkpoint",
    "load_trained_state",
    "load_weights",
    "read_weights_file",
    "required_multiple",
    "save_checkpoint",
]
