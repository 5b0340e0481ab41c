"""The fast path's optimisation step against a bare eager loop over the same network, in one process.

    python eval/bench_step.py --dataset_root=DATA [--policy=primenet] [--steps=2000] [--rounds=5]

Three loops take turns (interleaved rounds, so background load hits them alike), each on its own copy
of the same freshly built policy:

* ``bare``: pre-made preprocessed batches, the policy's model called directly, MSE on its heads
  (PrimeNet: both), ``loss.backward()``, Adam with torch's CPU default (single-tensor);
* ``bare_foreach``: the same with ``Adam(foreach=True)``;
* ``bare_fused``: the same with ``Adam(fused=True)``, the kernel of the plugin's optimizer preset;
* ``fast_path``: :func:`lerobot_primenet.training.optimization_steps` as ``fast_train`` runs it (batches
  gathered from the in-memory windows, the preprocessor, ``policy.forward``, the preset's optimizer);
* ``per_step_data``: the same loop with each batch gathered and preprocessed on its own, as the loop did
  before it prepared batches ahead (:class:`~lerobot_primenet.fast_data.PreparedBatches`).

Writes ``<name>.md/.json`` into ``--out`` with steps/s and fast_path / bare.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass
from pathlib import Path

import draccus
import torch
import torch.nn.functional as F  # noqa: N812

from lerobot_primenet.common.provenance import provenance, write_named_result


@dataclass
class StepBenchArgs:
    """Optimisation steps/s of the fast path and of a bare eager loop, same network and data."""

    dataset_root: str = ""  # a recorded LeRobotDataset (e.g. a sweep's Hopper demonstrations)
    repo_id: str = "local/hopper_noisy_velocity"
    policy: str = "primenet"
    batch_size: int = 64
    steps: int = 2000  # timed steps per loop and round
    rounds: int = 5
    # policy-config fields, e.g. the protocol's {"optimizer_lr": 1e-5, "optimizer_grad_clip_norm": 0}
    lr: float = 1e-5
    out: str = "eval/results/throughput"
    name: str = "step_speed"


def bare_loss(policy, batch) -> torch.Tensor:
    """The BC loss on the model's heads, without the policy's forward wrapper (PrimeNet: f and g)."""
    target = policy.target_actions(batch)
    outputs = policy.model(*policy.split_batch(batch))
    heads = outputs[:2] if isinstance(outputs, tuple) else (outputs,)
    return sum(F.mse_loss(head, target) for head in heads)


def main(argv: list[str] | None = None) -> dict:
    args = draccus.parse(StepBenchArgs, args=argv)
    if not args.dataset_root:
        raise ValueError("--dataset_root is required: a recorded LeRobotDataset folder.")
    torch.set_num_threads(1)
    torch.manual_seed(0)
    from lerobot.policies import make_policy, make_policy_config, make_pre_post_processors

    from lerobot_primenet.fast_data import EpochSampler, InMemoryWindows
    from lerobot_primenet.training import (
        open_training_dataset,
        optimization_steps,
        use_multi_tensor_kernels,
        without_redundant_checks,
    )

    config = make_policy_config(
        args.policy, device="cpu", push_to_hub=False, optimizer_lr=args.lr, optimizer_grad_clip_norm=0.0
    )
    dataset = open_training_dataset(args.repo_id, args.dataset_root, config)
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    sampler = EpochSampler(len(windows), args.batch_size, torch.Generator().manual_seed(0))
    batches = [preprocessor(windows.batch(sampler.next_indices())) for _ in range(50)]

    def bare(**kernel):
        model = copy.deepcopy(policy).train()
        optimizer = torch.optim.Adam(model.parameters(), lr=args.lr, **kernel)
        state = {"i": 0}

        def run(steps: int) -> None:
            for _ in range(steps):
                loss = bare_loss(model, batches[state["i"] % len(batches)])
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                state["i"] += 1

        return run

    def fast():
        model = copy.deepcopy(policy)
        optimizer = config.get_optimizer_preset().build(model.get_optim_params())
        loop_sampler = EpochSampler(len(windows), args.batch_size, torch.Generator().manual_seed(1))
        state = {"done": 0}

        def run(steps: int) -> None:
            first = state["done"] + 1
            last = state["done"] + steps
            for _ in optimization_steps(
                model, preprocessor, windows, loop_sampler, optimizer, None, 0, first, last, "bench"
            ):
                pass
            state["done"] = last

        return run

    def per_step_data():
        model = copy.deepcopy(policy).train()
        optimizer = config.get_optimizer_preset().build(model.get_optim_params())
        use_multi_tensor_kernels(optimizer)
        preprocess = without_redundant_checks(preprocessor)
        loop_sampler = EpochSampler(len(windows), args.batch_size, torch.Generator().manual_seed(1))

        def run(steps: int) -> None:
            for _ in range(steps):
                loss, _ = model.forward(preprocess(windows.batch(loop_sampler.next_indices())))
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()

        return run

    loops = {
        "bare": bare(foreach=False),
        "bare_foreach": bare(foreach=True),
        "bare_fused": bare(fused=True),
        "fast_path": fast(),
        "per_step_data": per_step_data(),
    }
    seconds = dict.fromkeys(loops, 0.0)
    for run in loops.values():
        run(50)  # warm-up
    for _ in range(args.rounds):
        for name, run in loops.items():
            start = time.perf_counter()
            run(args.steps)
            seconds[name] += time.perf_counter() - start
    total = args.steps * args.rounds
    rates = {name: total / s for name, s in seconds.items()}
    results = {
        "steps_per_s": rates,
        "fast_path_over_bare": rates["fast_path"] / rates["bare"],
        "fast_path_over_bare_foreach": rates["fast_path"] / rates["bare_foreach"],
        "fast_path_over_bare_fused": rates["fast_path"] / rates["bare_fused"],
        "bare_foreach_over_bare": rates["bare_foreach"] / rates["bare"],
        "fast_path_over_per_step_data": rates["fast_path"] / rates["per_step_data"],
    }
    lines = [
        f"Optimisation steps/s, {args.policy}, batch {args.batch_size}, 1 torch thread, "
        f"{args.rounds} interleaved rounds of {args.steps} steps ({Path(args.dataset_root).name})",
        "",
        "| loop | steps/s |",
        "|---|---|",
        *(f"| {name} | {rate:.0f} |" for name, rate in rates.items()),
        "",
        f"fast_path / bare = **{results['fast_path_over_bare']:.2f}**, "
        f"fast_path / bare_foreach = **{results['fast_path_over_bare_foreach']:.2f}**, "
        f"fast_path / bare_fused = **{results['fast_path_over_bare_fused']:.2f}**, "
        f"bare_foreach / bare = {results['bare_foreach_over_bare']:.2f}, "
        f"fast_path / per_step_data = {results['fast_path_over_per_step_data']:.2f}",
    ]
    meta = provenance("python eval/bench_step.py", argv)
    write_named_result(Path(args.out), args.name, meta, {"args": vars(args), **results}, lines)
    return results


if __name__ == "__main__":
    main()
