"""Pre/post-processors of the PrimeNet policy: the plugin's shared history pipeline (LeRobot looks up
``make_primenet_pre_post_processors`` here by convention).

Preprocessor: rename -> add batch dim -> observation check -> device -> normalize -> key input
(``primenet_key_input`` adds k(x) next to every history window; see
:mod:`lerobot_primenet.common.processor_history` for why the split lives there and how training and
evaluation inputs are kept identical). Postprocessor: unnormalize the action -> cpu.
"""

from ...common.processor_history import make_history_pre_post_processors

make_primenet_pre_post_processors = make_history_pre_post_processors
