"""Pre/post-processors of the bc policy: the plugin's shared history pipeline (LeRobot looks up
``make_bc_pre_post_processors`` here by convention)."""

from ...common.processor_history import make_history_pre_post_processors

make_bc_pre_post_processors = make_history_pre_post_processors
