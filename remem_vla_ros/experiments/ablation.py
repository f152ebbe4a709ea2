# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The paper's memory ablation on the simulated tasks, from nothing (``remem-vla ablation``).

1. demos: the scripted expert on every task, recorded as MCAP bags on the simulated clock
   (sim/fast_demos.py: the topics and rates gen-demos records through the real nodes);
2. one dataset: bag2dataset with its default profile over all tasks' bags;
2b. the backbone: the tiny backbone pretrained self-supervised on the dataset's frames
   (training/backbone_pretraining.py), frozen and shared by every variant; with
   ``backbone_steps=0`` the seeded random init instead (nearly blind, BENCHMARKS.md);
   ``pretrain_options`` set fields of its recipe (training/pretrain_config.py), e.g. an
   opening-oversampled frame bank;
3. training: the tiny preset jointly on all tasks, once per variant (same seed, data, steps;
   the total number of memory queries is the preset's in every variant);
4. evaluation: closed loop in fast mode on seeds no demo used, per variant and task; and a
   subset in ros mode (the real processes) for the first variant;
5. OUT/results.json, OUT/table.md (the table for BENCHMARKS.md) and OUT/ablation.png, with
   this call's variants and, after them, those earlier calls left in OUT that were trained
   for the same steps and evaluated with the same settings (results.json's
   ``earlier_variants``).

Every stage skips what a previous run of the same OUT already finished, so an interrupted run
resumes where it stopped. With ``jobs`` > 1, stages 3 and 4 (fast mode) run that many
variants side by side, each in a process of its own on its share of the cores (on 2 cores,
two variants at once, each on one thread, as BENCHMARKS.md's runs since the twenty-fifth
attempt were run by hand).
"""
from __future__ import annotations

import dataclasses
import functools
import json
import platform
import shutil
import time
from pathlib import Path
from typing import Any, Sequence

from remem_vla_ros.bag.profile import DEFAULT_IMAGE_FORMAT
from remem_vla_ros.cores import cores, side_by_side, threads_per_job

VARIANTS: dict[str, dict[str, Any]] = {
    'dual': {},                                            # the paper's full model
    'none': {'memory.levels': 'none'},                     # no recurrent queries
    'frame': {'memory.levels': 'frame'},                   # frame level only
    'chunk': {'memory.levels': 'chunk'},                   # chunk level only
    'dual-ema-anchor': {'memory.propagation': 'ema_anchor'},   # the other EMA reading
    'dual-no-pop': {'image_head.enabled': 'false'},        # no Past Observation Prediction
    # Not the paper's: the connector also reads the fed memory states (model/config.py).
    'dual-memory-state': {'connector.read_memory_state': 'true'},
    # Not the paper's either: POP weighted 10 times its lambda_img (0.5). At our 32 px target
    # the visual task's cue light is 12 of 1024 pixels (BENCHMARKS.md, twenty-third attempt).
    'dual-pop5': {'image_head.loss_weight': 5.0},
    # Nor this: the backbone's rows standardised before the connector (model/config.py,
    # ConnectorConfig.input_norm; BENCHMARKS.md, twenty-fourth attempt).
    'dual-input-norm': {'connector.input_norm': 'running'},
    **{f'dual-b{b:g}': {'memory.frame_beta': b, 'memory.chunk_beta': b}
       for b in (0.0, 0.3, 0.7, 0.9, 1.0)},                # the b sweep (0.5 is 'dual')
}
EVAL_SEED = 100_000       # evaluation seeds start here; demos use 0, 1, ...
# config/train/tiny.yaml's recipe (spelled out: an installed package has no config/ beside it).
TRAIN_RECIPE = ['model_preset=tiny', 'batch_size=8', 'lr=3e-4', 'lr_min=1e-6',
                'warmup_steps=50', 'weight_decay=0.01', 'grad_clip=1.0', 'seed=0',
                'log_every=50', 'checkpoint_every=1000']


def _stage(path: Path) -> bool:
    return (path / 'done.json').is_file()


def _done(path: Path, info: dict[str, Any]) -> None:
    (path / 'done.json').write_text(json.dumps(info, indent=2) + '\n')


def _stage_record(path: Path) -> dict[str, Any]:
    """What ``_done`` wrote for a finished stage."""
    return json.loads((path / 'done.json').read_text())


def _as_record(perturbation) -> dict[str, Any] | None:
    """How the demos were perturbed, for done.json and results.json (None: plain demos)."""
    return None if perturbation is None else dataclasses.asdict(perturbation)


def _seed_kind(balanced: bool) -> str:
    return 'balanced' if balanced else 'consecutive-seed'


def record(out: Path, tasks: list[str], demos: int, progress: bool,
           perturbation=None, image_format: str = DEFAULT_IMAGE_FORMAT,
           balanced: bool = False, task_options: dict[str, dict[str, Any]] | None = None
           ) -> None:
    """:param balanced: seeds in turns over the task's answers (sim/tasks/balanced.py), not
    0, 1, 2, ...
    :param task_options: per task, the task options every demo is played with."""
    from remem_vla_ros.sim.fast_demos import record_demos
    from remem_vla_ros.sim.tasks.balanced import balanced_seeds

    def options_of(task: str) -> dict[str, Any]:
        return (task_options or {}).get(task, {})

    for task in tasks:
        path = out / 'bags' / task
        if _stage(path):
            done = _stage_record(path)
            # A recording from before done.json named these was JPEG, consecutive seeds.
            recorded = done.get('image_format', 'jpeg')
            if recorded != image_format:
                raise ValueError(f'{path} holds {recorded} demos, not {image_format}: give '
                                 f'another --out')
            if done.get('balanced', False) != balanced:
                raise ValueError(f'{path} holds {_seed_kind(not balanced)} demos, not '
                                 f'{_seed_kind(balanced)} ones: give another --out')
            if done.get('options', {}) != options_of(task):
                raise ValueError(f'{path} holds demos with the task options '
                                 f'{done.get("options", {})}, not {options_of(task)}: give '
                                 'another --out')
            continue
        if path.exists():                    # an interrupted recording: start it over
            shutil.rmtree(path)
        start = time.monotonic()
        seeds = (balanced_seeds(task, demos, options=options_of(task)) if balanced
                 else range(demos))
        results = record_demos(task, seeds, path, options=options_of(task), progress=progress,
                               perturbation=perturbation, image_format=image_format)
        failed = [r for r in results if not r['success']]
        if failed:
            raise RuntimeError(f'the {task} expert failed {len(failed)} demos: {failed[:3]}')
        _done(path, {'demos': demos, 'seconds': round(time.monotonic() - start, 1),
                     'perturbation': _as_record(perturbation), 'image_format': image_format,
                     'balanced': balanced, 'options': options_of(task)})


def convert(out: Path, tasks: list[str], progress: bool,
            image_format: str = DEFAULT_IMAGE_FORMAT) -> Path:
    """:param image_format: how the dataset stores frames; 'png' keeps PNG demos lossless."""
    from remem_vla_ros.bag.converter import convert as bag2dataset
    from remem_vla_ros.bag.profile import load_profile
    dataset = out / 'dataset'
    if not (dataset / 'meta' / 'info.json').is_file():
        profile = dataclasses.replace(load_profile(), image_format=image_format)
        bag2dataset([out / 'bags' / t for t in tasks], dataset, profile, workers=2,
                    progress=progress)
    return dataset


def _check_backbone_options(backbone_steps: int, overrides: list[str]) -> None:
    """One backbone: the script's pretrained one or a named one, found out before the demos."""
    if backbone_steps and any(o.startswith('model.backbone.pretrained=') for o in overrides):
        raise ValueError('--backbone-steps > 0 pretrains OUT/backbone, and a '
                         'model.backbone.pretrained training option names another: drop one '
                         '(--backbone-steps 0 trains on the named backbone)')


def pretrain_recipe(steps: int, options: dict[str, Any] | None = None):
    """The backbone's PretrainConfig (None for steps 0): ``steps`` and ``options``, its other
    fields; called before the demos. :raises ValueError: an unknown or bad field, or options
    with nothing to pretrain."""
    from remem_vla_ros.training.pretrain_config import PretrainConfig
    options = dict(options or {})
    if not steps:
        if options:
            raise ValueError(f'pretrain options {sorted(options)} with --backbone-steps 0: '
                             'nothing is pretrained')
        return None
    fields = {f.name for f in dataclasses.fields(PretrainConfig)} - {'steps'}
    unknown = sorted(set(options) - fields)
    if unknown:
        raise ValueError(f'unknown pretrain option(s) {unknown} (the steps are '
                         f'--backbone-steps); known: {", ".join(sorted(fields))}')
    return PretrainConfig(steps=steps, **options)       # PretrainError (a ValueError) if bad


def pretrain_backbone(out: Path, dataset: Path, steps: int, progress: bool,
                      train_overrides: Sequence[str] = (),
                      pretrain_options: dict[str, Any] | None = None) -> Path | None:
    """OUT/backbone, pretrained once for every variant; None for the seeded init (steps 0).

    The backbone is the one the training options ask for (``model.backbone.width=128`` with
    ``model.memory.width=128`` pretrains a 128-wide one), so the variants can load it, with the
    recipe ``pretrain_recipe`` makes of ``steps`` and ``pretrain_options``.
    """
    recipe = pretrain_recipe(steps, pretrain_options)
    if recipe is None:
        return None
    from remem_vla_ros.training.backbone_pretraining import RECIPE_FILE, pretrain
    from remem_vla_ros.training.config import load_train_config
    policy_config = load_train_config(None, [*TRAIN_RECIPE, *train_overrides]).policy_config()
    wanted = policy_config.backbone.weight_fields()
    path = out / 'backbone'
    if (path / RECIPE_FILE).is_file():
        recorded = json.loads((path / RECIPE_FILE).read_text())
        differ = [f'{k}: {recorded["backbone"].get(k)!r} there, {wanted[k]!r} now'
                  for k in wanted if recorded['backbone'].get(k) != wanted[k]]
        # The recipe fields asked for (its seed is the one a given-up seed led to).
        differ += [f'{k}: {recorded["recipe"].get(k)!r} there, {v!r} now'
                   for k, v in (pretrain_options or {}).items()
                   if recorded['recipe'].get(k) != getattr(recipe, k)]
        if differ:
            raise ValueError(f'{path} was pretrained with another backbone config or recipe ('
                             + ', '.join(differ)
                             + '): use another --out, or the options it was run with')
    else:
        if path.exists():                    # interrupted: start it over
            shutil.rmtree(path)
        pretrain(dataset, path, policy_config, recipe, progress)
    return path


def _variant_options(variant: str) -> list[str]:
    """The training overrides that make ``variant``."""
    return [f'model.{k}={v}' for k, v in VARIANTS[variant].items()]


def _check_ddim_steps(ddim_steps: int, variants: list[str], overrides: list[str]) -> None:
    """Every variant's head can run ``ddim_steps``: found out now, not after its training."""
    from remem_vla_ros.training.config import load_train_config
    for variant in variants:
        head = load_train_config(None, [*TRAIN_RECIPE, *_variant_options(variant),
                                        *overrides]).policy_config().action_head
        if not head.fits_ddim_steps(ddim_steps):
            raise ValueError(f'--ddim-steps must be in [1, {head.train_steps}] (the DDPM '
                             f'timesteps {variant} trains with), got {ddim_steps}')


def train(out: Path, dataset: Path, variant: str, steps: int, overrides: list[str],
          progress: bool = True) -> Path:
    from remem_vla_ros.cli.train import main as train_main
    run = out / 'runs' / variant
    if _stage(run):
        trained = _stage_record(run).get('steps')
        if trained is not None and trained != steps:
            # Reused, it would be reported as a run of the steps asked.
            raise ValueError(f'{run} was trained for {trained} steps, not {steps}: give '
                             f'another --out, or the same --steps')
        return run
    start = time.monotonic()
    args = [*TRAIN_RECIPE, f'dataset={dataset}', f'out={run}', f'steps={steps}',
            *_variant_options(variant), *overrides,
            f'progress={str(progress).lower()}']
    if (run / 'checkpoints').is_dir():
        args.append('resume=true')
    if train_main(args, prog=f'ablation train {variant}') != 0:
        raise RuntimeError(f'training {variant} failed')
    import torch
    _done(run, {'steps': steps, 'seconds': round(time.monotonic() - start, 1),
                'torch_threads': torch.get_num_threads(), 'args': args})
    return run


def evaluate(out: Path, run: Path, variant: str, task: str, episodes: int, mode: str,
             progress: bool, execute_ticks: int | None = None,
             ddim_steps: int | None = None, options: dict[str, Any] | None = None,
             schedule_phase: str = 'locked', jobs: int = 1) -> dict[str, Any]:
    """:param options: the task options every episode is played with (the demos' ones).
    :param schedule_phase: sim/evaluation.py run_episode's (in ros mode policy_node draws the
        same, ros/graph_evaluation.py).
    :param jobs: fast mode: episodes played side by side (sim/evaluation.py evaluate)."""
    path = out / 'eval' / mode / variant / f'{task}.json'
    options = options or {}
    if path.is_file():
        done = json.loads(path.read_text())
        asked = _evaluation_settings(execute_ticks, ddim_steps, options, schedule_phase)
        given = _evaluated_with(done)
        if given != asked:
            raise ValueError(f'{path} was evaluated with {given}, not {asked}: give another '
                             '--out or remove it')
        return done
    start = time.monotonic()
    if mode == 'ros':
        from remem_vla_ros.ros.graph_evaluation import evaluate_ros as run_eval
        extra = {}
    else:
        from remem_vla_ros.sim.evaluation import evaluate as run_eval
        extra = {'jobs': jobs}
    result = run_eval(task, episodes, 'checkpoint', seed=EVAL_SEED, options=options,
                      checkpoint=str(run), progress=progress, execute_ticks=execute_ticks,
                      ddim_steps=ddim_steps, schedule_phase=schedule_phase, **extra)
    result['execute_ticks'] = execute_ticks
    result['ddim_steps'] = ddim_steps
    result['options'] = options
    result['seconds'] = round(time.monotonic() - start, 1)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + '\n')
    return result


def _evaluation_settings(execute_ticks: int | None, ddim_steps: int | None,
                         options: dict[str, Any] | None, schedule_phase: str
                         ) -> dict[str, Any]:
    """What makes two evaluations of one checkpoint comparable."""
    return {'execute_ticks': execute_ticks, 'ddim_steps': ddim_steps, 'options': options or {},
            'schedule_phase': schedule_phase}


def _evaluated_with(result: dict[str, Any]) -> dict[str, Any]:
    """The settings an evaluation's JSON records; one from before results named their options
    (their schedule phase) had none (a locked one)."""
    return _evaluation_settings(result.get('execute_ticks'), result.get('ddim_steps'),
                                result.get('options', {}), result.get('schedule_phase', 'locked'))


def earlier_variants(out: Path, variants: Sequence[str], steps: int, tasks: Sequence[str],
                     mode: str, settings: dict[str, dict[str, Any]]
                     ) -> tuple[dict[str, dict[str, dict]], dict[str, str]]:
    """Variants an earlier call trained and evaluated in ``out`` that this one did not name,
    so that the table holds every row the directory has (a call naming one more variant
    wrote a table of that one alone). Only comparable rows: trained for ``steps``, and per
    task evaluated with ``settings[task]`` (_evaluation_settings).

    :return: their results per task, in VARIANTS' order, and why each other one found was
        left out."""
    found: dict[str, dict[str, dict]] = {}
    left_out: dict[str, str] = {}
    for variant in VARIANTS:
        run_dir = out / 'runs' / variant
        if variant in variants or not _stage(run_dir):
            continue
        trained = _stage_record(run_dir).get('steps')
        if trained != steps:
            left_out[variant] = f'trained for {trained} steps, not {steps}'
            continue
        per_task, other = {}, []
        for task in tasks:
            path = out / 'eval' / mode / variant / f'{task}.json'
            if not path.is_file():
                continue
            result = json.loads(path.read_text())
            if _evaluated_with(result) == settings[task]:
                per_task[task] = result
            else:
                other.append(task)
        if per_task:
            found[variant] = per_task
        elif other:
            left_out[variant] = f'evaluated with other settings on {", ".join(other)}'
    return found, left_out


def _heading(task: str, task_options: dict[str, dict[str, Any]] | None) -> str:
    """A task with the options it was played with: 'visual cue_s=10'."""
    options = (task_options or {}).get(task)
    return ' '.join([task, *(f'{k}={v}' for k, v in (options or {}).items())])


def table(results: dict[str, dict[str, dict]], tasks: list[str], mode: str,
          task_options: dict[str, dict[str, Any]] | None = None) -> str:
    """Markdown: success % (95 % interval) per variant and task, and the average; a task
    played with options is headed by them (visual cue_s=10)."""
    headings = [_heading(task, task_options) for task in tasks]
    lines = [f'| variant ({mode}) | ' + ' | '.join(headings) + ' | average |',
             '|---|' + '---|' * (len(tasks) + 1)]
    chance: dict[str, float] = {}
    for variant, per_task in results.items():
        cells, rates = [], []
        for task in tasks:
            r = per_task.get(task)
            if r is None:
                cells.append('-')
                continue
            rates.append(r['success_rate'])
            low, high = r['ci95']
            cells.append(f'{100 * r["success_rate"]:.0f} ({100 * low:.0f}-{100 * high:.0f}), '
                         f'n={r["episodes"]}')
            chance[task] = r['chance']
        average = f'{100 * sum(rates) / len(rates):.1f}' if rates else '-'
        lines.append(f'| {variant} | ' + ' | '.join(cells) + f' | {average} |')
    if chance:
        lines.append('| chance | ' + ' | '.join(f'{100 * chance[t]:.0f}' if t in chance else '-'
                                                for t in tasks)
                     + f' | {100 * sum(chance.values()) / len(chance):.1f} |')
    return '\n'.join(lines)


def plot(results: dict[str, dict[str, dict]], tasks: list[str], path: Path,
         task_options: dict[str, dict[str, Any]] | None = None) -> None:
    """One panel per task, a horizontal bar per variant with its 95 % interval and its
    success written at its end, chance dotted. Variants are rows, not legend entries, so
    that nine of them stay readable (a legend covered the bars)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    variants = list(results)
    rows = np.arange(len(variants))
    fig, axes = plt.subplots(1, len(tasks), sharey=True, squeeze=False,
                             figsize=(1.6 + 2.6 * len(tasks), 0.9 + 0.32 * len(variants)))
    for ax, task in zip(axes[0], tasks):
        for row, variant in zip(rows, variants):
            r = results[variant].get(task)
            if r is None:
                ax.text(0.01, row, 'not run', va='center', fontsize=7, color='0.5')
                continue
            rate, (low, high) = r['success_rate'], r['ci95']
            ax.barh(row, rate, 0.7, xerr=[[rate - low], [high - rate]], capsize=2,
                    color=f'C{row % 10}')
            ax.text(high + 0.02, row, f'{100 * rate:.0f} %', va='center', fontsize=7)
        chance = next((p[task]['chance'] for p in results.values() if task in p), None)
        if chance is not None:
            ax.axvline(chance, color='k', linestyle='dotted', linewidth=1)
        ax.set_xlim(0, 1.15)
        ax.set_xticks([0, 0.25, 0.5, 0.75, 1])
        ax.set_xlabel('success (dotted: chance)')
        ax.set_title(_heading(task, task_options), fontsize=9)
    axes[0][0].set_yticks(rows, variants, fontsize=8)
    axes[0][0].invert_yaxis()              # the first variant on top, as in the table
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _variant(out: Path, dataset: Path, variant: str, steps: int, train_overrides: list[str],
             progress: bool, tasks: list[str], eval_episodes: int, execute_ticks: int | None,
             ddim_steps: int | None, task_options: dict[str, dict[str, Any]],
             schedule_phase: str = 'locked', eval_jobs: int = 1
             ) -> tuple[float, dict[str, dict]]:
    """Train one variant and evaluate it in fast mode; :return: its training seconds and
    its results per task. ``eval_jobs``: its evaluation's episodes side by side."""
    run_dir = train(out, dataset, variant, steps, train_overrides, progress)
    seconds = _stage_record(run_dir)['seconds']
    # The b sweep is the paper's long-horizon check; the rest run on every task.
    variant_tasks = ['long_horizon'] if variant.startswith('dual-b') and \
        'long_horizon' in tasks else tasks
    return seconds, {t: evaluate(out, run_dir, variant, t, eval_episodes, 'fast', progress,
                                 execute_ticks, ddim_steps, task_options.get(t),
                                 schedule_phase, eval_jobs)
                     for t in variant_tasks}


def _variant_in_worker(arguments: dict[str, Any], variant: str
                       ) -> tuple[float, dict[str, dict]]:
    return _variant(variant=variant, progress=False, **arguments)


def _variants_side_by_side(jobs: int, variants: list[str], arguments: dict[str, Any]
                           ) -> dict[str, tuple[float, dict[str, dict]]]:
    """``_variant`` for every variant, ``jobs`` processes at a time, each with its share of
    the cores; no progress bars (they would interleave), a line per finished variant instead."""
    def finished(variant: str, result: tuple[float, dict[str, dict]]) -> None:
        print(f'ablation: {variant} trained ({result[0]:.0f} s) and evaluated', flush=True)
    results = side_by_side(jobs, functools.partial(_variant_in_worker, arguments), variants,
                           finished)
    return dict(zip(variants, results))


def run(out: Path, tasks: list[str], variants: list[str], demos: int, steps: int,
        eval_episodes: int, ros_episodes: int, train_overrides: list[str],
        progress: bool = True, backbone_steps: int = 3000, execute_ticks: int | None = None,
        perturbation=None, image_format: str = DEFAULT_IMAGE_FORMAT,
        balanced: bool = False, ddim_steps: int | None = None,
        task_options: dict[str, dict[str, Any]] | None = None, jobs: int = 1,
        pretrain_options: dict[str, Any] | None = None,
        schedule_phase: str = 'locked') -> dict[str, Any]:
    """The whole experiment into ``out`` (see the module doc).

    :param execute_ticks: ControllerConfig.execute_ticks for every evaluation (None: its
        default, replan every tick).
    :param perturbation: record perturbed demos (sim/perturbation.py), or None for plain ones.
    :param image_format: the demos' camera frames and the dataset's, 'jpeg' or 'png'
        (lossless: the frames evaluation renders; sim/fast_demos.py).
    :param balanced: demos whose seeds take turns over each task's answers (as many demos
        start on every spatial pad; sim/tasks/balanced.py), not consecutive seeds.
    :param ddim_steps: DDIM steps per chunk in every evaluation (policy_node's ddim_steps;
        None: each checkpoint's own sample_steps).
    :param task_options: per task, task options its demos and evaluations are played with
        (visual ``{'cue_s': 10.0}``: the cue light stays on through the decision, a control
        that needs no memory); unset ones are drawn from each episode's seed.
    :param jobs: variants trained and evaluated side by side (module doc).
    :param pretrain_options: fields of the backbone's pretraining recipe other than its steps
        (``{'opening_frames': 40, 'opening_share': 0.3}``).
    :param schedule_phase: every evaluation's (sim/evaluation.py run_episode, and in ros mode
        policy_node's draw_schedule_phase): 'random' draws the phase of each episode's chunk
        schedule, 'locked' starts it at the episode's first tick.
    """
    out = Path(out)
    if jobs < 1:
        raise ValueError(f'jobs must be >= 1, got {jobs}')
    from remem_vla_ros.sim.evaluation import check_schedule_phase
    check_schedule_phase(schedule_phase)
    task_options = {t: dict(o) for t, o in (task_options or {}).items() if o}
    stray = sorted(set(task_options) - set(tasks))
    if stray:
        raise ValueError(f'task options for {", ".join(stray)}, which are not among the tasks '
                         f'{tasks}')
    out.mkdir(parents=True, exist_ok=True)
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise ValueError(f'unknown variant(s) {unknown}; known: {list(VARIANTS)}')
    if ddim_steps is not None:
        _check_ddim_steps(ddim_steps, variants, train_overrides)
    _check_backbone_options(backbone_steps, train_overrides)
    pretrain_options = dict(pretrain_options or {})
    pretrain_recipe(backbone_steps, pretrain_options)     # a bad option, before the demos
    started = time.monotonic()
    record(out, tasks, demos, progress, perturbation, image_format, balanced, task_options)
    dataset = convert(out, tasks, progress, image_format)
    backbone = pretrain_backbone(out, dataset, backbone_steps, progress, train_overrides,
                                 pretrain_options)
    if backbone is not None:
        train_overrides = [f'model.backbone.pretrained={backbone}', *train_overrides]
    results: dict[str, dict[str, dict]] = {'fast': {}, 'ros': {}}
    arguments = dict(out=out, dataset=dataset, steps=steps, train_overrides=train_overrides,
                     tasks=tasks, eval_episodes=eval_episodes, execute_ticks=execute_ticks,
                     ddim_steps=ddim_steps, task_options=task_options,
                     schedule_phase=schedule_phase)
    if jobs > 1 and len(variants) > 1:
        per_variant = _variants_side_by_side(min(jobs, len(variants)), variants, arguments)
    else:
        # In this process, a variant still gets the share of the cores --jobs gives it: with
        # --jobs 2 and one variant named, beside another job, a training on torch's default 2
        # threads took 3.2 s a step against 0.2 s on one (BENCHMARKS.md, forty-fifth attempt).
        # Its evaluation plays --jobs episodes at a time, as the variants would have.
        if jobs > 1:
            import torch
            torch.set_num_threads(threads_per_job(jobs))
        per_variant = {v: _variant(variant=v, progress=progress, eval_jobs=jobs, **arguments)
                       for v in variants}
    timings = {v: seconds for v, (seconds, _) in per_variant.items()}
    results['fast'] = {v: per_task for v, (_, per_task) in per_variant.items()}
    if ros_episodes and variants:
        run_dir = out / 'runs' / variants[0]
        results['ros'][variants[0]] = {t: evaluate(out, run_dir, variants[0], t, ros_episodes,
                                                   'ros', progress, execute_ticks,
                                                   ddim_steps, task_options.get(t),
                                                   schedule_phase)
                                       for t in tasks}
    # The rows earlier calls left in this directory join the table (after this call's).
    settings = {t: _evaluation_settings(execute_ticks, ddim_steps, task_options.get(t),
                                        schedule_phase) for t in tasks}
    earlier: dict[str, list[str]] = {}
    for mode in ('fast', 'ros'):
        found, left_out = earlier_variants(out, variants, steps, tasks, mode, settings)
        results[mode].update(found)
        earlier[mode] = list(found)
        for variant, why in left_out.items():
            print(f'ablation: {variant} ({mode}) is not in the table: {why}', flush=True)
    for variant in earlier['fast'] + earlier['ros']:
        timings.setdefault(variant, _stage_record(out / 'runs' / variant).get('seconds'))
    summary = {'tasks': tasks, 'variants': variants, 'earlier_variants': earlier,
               'demos_per_task': demos, 'steps': steps,
               'backbone_steps': backbone_steps, 'pretrain_options': pretrain_options,
               'execute_ticks': execute_ticks,
               'ddim_steps': ddim_steps, 'schedule_phase': schedule_phase,
               'perturbation': _as_record(perturbation), 'image_format': image_format,
               'balanced': balanced, 'task_options': task_options,
               'eval_episodes': eval_episodes, 'ros_episodes': ros_episodes, 'jobs': jobs,
               'train_overrides': train_overrides, 'train_seconds': timings,
               'total_seconds': round(time.monotonic() - started, 1),
               'machine': f'{platform.machine()}, {platform.processor() or "cpu"}, '
                          f'{cores()} cores', 'results': results}
    (out / 'results.json').write_text(json.dumps(summary, indent=2) + '\n')
    text = table(results['fast'], tasks, 'fast', task_options)
    if results['ros']:
        text += '\n\n' + table(results['ros'], tasks, 'ros', task_options)
    (out / 'table.md').write_text(text + '\n')
    plot(results['fast'], tasks, out / 'ablation.png', task_options)
    return summary
