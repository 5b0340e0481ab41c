"""A local stand-in for the Hugging Face Hub, for subprocesses of the tests.

Put this folder on PYTHONPATH and set LOCAL_HUB_DIR: Python imports ``sitecustomize`` at start-up, and
this one replaces ``HfApi.create_repo`` / ``HfApi.upload_folder`` -- the two calls every LeRobot push
goes through -- with copies into ``$LOCAL_HUB_DIR/<repo_id>/``. Everything above those calls (LeRobot's
push code, the plugin's cards) runs for real.
"""

import os

if os.environ.get("LOCAL_HUB_DIR"):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import local_hub

    local_hub.install(Path(os.environ["LOCAL_HUB_DIR"]))
