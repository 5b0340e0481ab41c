"""How much each checkpoint's action varies with its input: a collapse check for a sweep's runs.

A thin entry point to :mod:`lerobot_primenet.bench.action_spread` (its docstring has the
usage), run from the repository root.
"""

from lerobot_primenet.bench.action_spread import main

if __name__ == "__main__":
    main()
