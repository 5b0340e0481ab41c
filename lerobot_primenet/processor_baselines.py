"""Pre/post-processors of the baseline policies: the plugin's shared history pipeline, one factory per
policy type (LeRobot looks up ``make_<type>_pre_post_processors`` in this module by convention)."""

from __future__ import annotations

from .common.processor_history import make_history_pre_post_processors

make_bc_pre_post_processors = make_history_pre_post_processors
make_average_ensemble_pre_post_processors = make_history_pre_post_processors
make_history_dropout_pre_post_processors = make_history_pre_post_processors
make_keyframe_pre_post_processors = make_history_pre_post_processors
make_fca_pre_post_processors = make_history_pre_post_processors
make_rap_pre_post_processors = make_history_pre_post_processors
make_palr_pre_post_processors = make_history_pre_post_processors
