"""Model cards for the plugin's policies, generated offline.

LeRobot's ``PreTrainedPolicy.generate_model_card`` renders its own template (which knows nothing of
this plugin) and then calls ``card.validate()``, which needs the Hub. The plugin's policies override it
with :func:`build_model_card`: the same ``huggingface_hub.ModelCard.from_template`` machinery and the
same training/dataset context LeRobot collects (``_build_card_context``), with this plugin's template:
what the method is, its citation, ``pip install lerobot_policy_primenet`` first, the training command,
dataset, env, evaluation metrics when known, and the full config. No network access.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from huggingface_hub import ModelCard, ModelCardData
from lerobot.policies.pretrained import _build_card_context

from .method_registry import METHODS

PLUGIN = "lerobot_policy_primenet"

TEMPLATE = """---
{{ card_data }}
---

# {{ policy_type }} policy{% if repo_id %}: {{ repo_id }}{% endif %}

{{ summary }}

> Loading this policy needs the LeRobot plugin **`{{ plugin }}`** installed next to `lerobot`
> (it registers the `{{ policy_type }}` policy type and its processor steps).

## How to use

```bash
pip install {{ plugin }}
lerobot-eval --policy.path={{ repo_id or "<this repo id>" }} {{ env_args }}
```

## Training

```bash
{{ train_command }}
```
{% if training %}
- steps: {{ training.steps }}, batch size: {{ training.batch_size }}, seed: {{ training.seed }}, optimizer: {{ training.optimizer }} (lr {{ training.lr }}), lerobot {{ training.lerobot_version }}
{% endif %}{% if dataset %}- dataset: `{{ dataset.repo_id }}` ({{ dataset.episodes }} episodes, {{ dataset.frames }} frames at {{ dataset.fps }} fps; tasks: {{ dataset.tasks | join(", ") }})
{% endif %}{% if env %}- env: `{{ env }}`
{% endif %}- inputs: {% for key, ft in input_features.items() %}`{{ key }}` {{ ft.shape | list }}{% if not loop.last %}, {% endif %}{% endfor %}; output: {% for key, ft in output_features.items() %}`{{ key }}` {{ ft.shape | list }}{% endfor %}

## Evaluation
{% if metrics %}
| metric | value |
|---|---|
{% for name, value in metrics.items() %}| {{ name }} | {{ value }} |
{% endfor %}{% else %}
No evaluation metrics were recorded with this checkpoint.
{% endif %}
## Config

```json
{{ config_json }}
```

{% if bibtex %}## Citation

```bibtex
{{ bibtex }}
```
{% endif %}"""


def metrics_from_eval_info(eval_info: dict | None) -> dict:
    """The scalar metrics of a `lerobot-eval` ``eval_info.json`` (its ``overall`` block)."""
    if not eval_info:
        return {}
    overall = eval_info.get("overall", eval_info)
    return {
        k: round(v, 3) if isinstance(v, float) else v
        for k, v in overall.items()
        if isinstance(v, (int, float))
    }


def training_command(policy_type: str, cfg) -> str:
    """A `lerobot-train` command that reproduces the run's main settings (or a template without cfg)."""
    if cfg is None:
        return f"lerobot-train --policy.type={policy_type} --dataset.repo_id=<dataset>"
    parts = [
        "lerobot-train",
        f"--policy.type={policy_type}",
        f"--dataset.repo_id={cfg.dataset.repo_id}",
        f"--steps={cfg.steps}",
        f"--batch_size={cfg.batch_size}",
        f"--seed={cfg.seed}",
    ]
    if cfg.env is not None:
        parts.append(f"--env.type={cfg.env.type}")
        if getattr(cfg.env, "task", None):
            parts.append(f"--env.task={cfg.env.task}")
    return " \\\n  ".join(parts)


def build_model_card(
    policy, dataset_repo_id: str | None, cfg=None, dataset_meta=None, eval_info: dict | None = None
):
    """Render the plugin's model card for ``policy`` (no network access)."""
    config = policy.config
    policy_type = config.type
    method = METHODS.get(policy_type)
    summary = method.summary if method else f"A **{policy_type}** policy."
    bibtex = method.citation if method else ""
    context = _build_card_context(cfg, dataset_meta, config.input_features, config.output_features)
    env = None
    env_args = "--env.type=<env> --env.task=<task>"
    if cfg is not None and cfg.env is not None:
        env = f"{cfg.env.type}" + (f" / {cfg.env.task}" if getattr(cfg.env, "task", None) else "")
        env_args = f"--env.type={cfg.env.type}" + (
            f" --env.task={cfg.env.task}" if getattr(cfg.env, "task", None) else ""
        )
    if eval_info is None and cfg is not None and cfg.output_dir is not None:
        candidate = Path(cfg.output_dir) / "eval_info.json"
        if candidate.exists():
            eval_info = json.loads(candidate.read_text())
    card_data = ModelCardData(
        license=config.license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted(set(config.tags or []) | {"robotics", "lerobot", policy_type, "primenet-plugin"}),
        model_name=policy_type,
        datasets=dataset_repo_id,
    )
    config_json = json.dumps(asdict(config), indent=2, default=str)
    return ModelCard.from_template(
        card_data,
        template_str=TEMPLATE,
        policy_type=policy_type,
        repo_id=config.repo_id,
        plugin=PLUGIN,
        summary=summary,
        bibtex=bibtex,
        env=env,
        env_args=env_args,
        train_command=training_command(policy_type, cfg),
        metrics=metrics_from_eval_info(eval_info),
        config_json=config_json,
        **context,
    )


class ModelCardMixin:
    """Replaces LeRobot's hub-validated card with :func:`build_model_card` for the plugin's policies."""

    def generate_model_card(self, dataset_repo_id, model_type, license, tags, cfg=None, dataset_meta=None):
        return build_model_card(self, dataset_repo_id, cfg=cfg, dataset_meta=dataset_meta)
