"""Pre/post-processors of the palr policy: the plugin's shared history pipeline (LeRobot looks up
``make_palr_pre_post_processors`` here by convention)."""

from ...common.processor_history import make_history_pre_post_processors

make_palr_pre_post_processors = make_history_pre_post_processors
