"""The copycat diagnostics over a benchmark sweep's trained runs, tabulated as mean ± std over seeds.

A thin entry point to :mod:`lerobot_primenet.bench.copycat_diagnostics` (its docstring has the
usage), run from the repository root.
"""

from lerobot_primenet.bench.copycat_diagnostics import main

if __name__ == "__main__":
    main()
