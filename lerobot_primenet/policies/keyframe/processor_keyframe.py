"""Pre/post-processors of the keyframe policy: the plugin's shared history pipeline (LeRobot looks up
``make_keyframe_pre_post_processors`` here by convention)."""

from ...common.processor_history import make_history_pre_post_processors

make_keyframe_pre_post_processors = make_history_pre_post_processors
