"""The perception probe: how easy the copycat shortcut is relative to its cause on a recording with
privileged labels.

A thin entry point to :mod:`lerobot_primenet.bench.perception_probe` (its docstring has the
usage), run from the repository root.
"""

from lerobot_primenet.bench.perception_probe import main

if __name__ == "__main__":
    main()
