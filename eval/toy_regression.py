"""The paper's 1-D regression experiment (section 4.1, table 1, appendix A figure).

A thin entry point to :mod:`lerobot_primenet.bench.toy_regression` (its docstring has the
usage), run from the repository root.
"""

from lerobot_primenet.bench.toy_regression import main

if __name__ == "__main__":
    main()
