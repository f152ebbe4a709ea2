# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``remem-vla``: one CLI with subcommands. Heavy imports happen inside each subcommand."""
from __future__ import annotations

import argparse
import sys


def _arm_demo(args: argparse.Namespace) -> int:
    from remem_vla_ros.ros.trajectory_demo import run_demo
    return run_demo(duration_s=args.duration, rate_hz=args.rate)


def _demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from remem_vla_ros.experiments.memory_demo import run_demo
    if not _execute_ticks_valid(args, 'demo'):
        return 2
    if not _ddim_steps_valid(args, 'demo'):
        return 2
    task_options = _per_task_options(args, 'demo')
    if task_options is None:
        return 2
    try:
        results = run_demo(args.checkpoint, args.tasks, Path(args.out), args.episodes,
                           progress=not args.no_progress, execute_ticks=args.execute_ticks,
                           ddim_steps=args.ddim_steps,
                           stamp_trajectories=args.stamp_trajectories,
                           task_options=task_options)
    except (FileNotFoundError, ValueError) as error:
        print(f'remem-vla demo: {error}', file=sys.stderr)
        return 2
    print(f'plot: {Path(args.out) / "demo.png"}, strips: {Path(args.out) / "strips"}/, '
          f'timelines: {Path(args.out) / "timelines"}/')
    return 0 if results else 1


def _bench(args: argparse.Namespace) -> int:
    from remem_vla_ros.bench.mock_arm_jitter import run
    return run(rates_hz=args.rate, duration_s=args.duration)


def _bench_model(args: argparse.Namespace) -> int:
    from remem_vla_ros.bench.model_latency import run
    return run(preset_name=args.preset, ticks=args.ticks, warmup=args.warmup, device=args.device,
               random_weights=args.random_weights, train_batch=args.train_batch,
               train_steps=args.train_steps, camera_size=args.camera_size, pop=not args.no_pop)


def _bench_policy_node(args: argparse.Namespace) -> int:
    from remem_vla_ros.bench.policy_node_latency import run
    return run(duration_s=args.duration, preset_name=args.preset)


def _bench_sim(args: argparse.Namespace) -> int:
    from remem_vla_ros.bench.sim_throughput import run
    return run(task=args.task, episodes=args.episodes)


def _bench_bag2dataset(args: argparse.Namespace) -> int:
    from remem_vla_ros.bench.bag2dataset_throughput import run
    return run(duration_s=args.duration, width=args.width, height=args.height,
               compressed=not args.raw, bags=args.bags, workers=args.workers)


def _bag2dataset(args: argparse.Namespace) -> int:
    from remem_vla_ros.cli.bag2dataset import main as bag2dataset
    return bag2dataset(args.args, prog='remem-vla bag2dataset')


def _train(args: argparse.Namespace) -> int:
    from remem_vla_ros.cli.train import main as train
    return train(args.args, prog='remem-vla train')


def _task_options(args: argparse.Namespace, command: str) -> dict | None:
    """--task-option key=value items as a dict, checked against --task (a bad option fails
    before any work); None, after one line on stderr, if they are malformed or invalid."""
    return _checked_options(args.task, args.task_option, args.seed, command)


def _checked_options(task: str, items: list[str], seed: int, command: str) -> dict | None:
    """key=value items as a dict, checked by building ``task``'s episode ``seed`` with them;
    None, after one line on stderr, if they are malformed or invalid."""
    from remem_vla_ros.ros.parameters import ParameterError
    from remem_vla_ros.ros.sim_scene_node import parse_options
    from remem_vla_ros.sim.tasks import make_episode
    try:
        options = parse_options(items)
        make_episode(task, seed, **options)
    except (ParameterError, ValueError) as error:
        print(f'remem-vla {command}: {error}', file=sys.stderr)
        return None
    return options


def _checkpoint_readable(checkpoint: str, command: str) -> bool:
    """``checkpoint`` is a checkpoint directory (reported in one line if not), checked before
    any episode is run or output written."""
    from remem_vla_ros.model.checkpoint import CheckpointError, read_info
    try:
        read_info(checkpoint)
    except CheckpointError as error:
        print(f'remem-vla {command}: {error}', file=sys.stderr)
        return False
    return True


def _execute_ticks_valid(args: argparse.Namespace, command: str) -> bool:
    """--execute-ticks is unset or >= 1 (reported if not)."""
    if args.execute_ticks is not None and args.execute_ticks < 1:
        print(f'remem-vla {command}: --execute-ticks must be >= 1, got {args.execute_ticks}',
              file=sys.stderr)
        return False
    return True


def _ddim_steps_valid(args: argparse.Namespace, command: str,
                      checkpoint: str | None = None) -> bool:
    """--ddim-steps is unset, or in [1, the checkpoint's DDPM timesteps] (reported if not):
    checked here, before policy_node would refuse it in a graph that then never ticks.
    ``checkpoint``: the one to check against (default: --checkpoint)."""
    if args.ddim_steps is None:
        return True
    head = None
    checkpoint = checkpoint or getattr(args, 'checkpoint', None)
    if checkpoint:      # ablation trains its own: checked there
        from remem_vla_ros.model.checkpoint import CheckpointError, read_info
        try:
            head = read_info(checkpoint).config.action_head
        except (CheckpointError, OSError):
            pass            # reported by _checkpoint_readable, or where it is loaded
    if not (head.fits_ddim_steps(args.ddim_steps) if head else args.ddim_steps >= 1):
        bound = f'in [1, {head.train_steps}] (the checkpoint\'s DDPM timesteps)' if head \
            else '>= 1'
        print(f'remem-vla {command}: --ddim-steps must be {bound}, got {args.ddim_steps}',
              file=sys.stderr)
        return False
    return True


def add_control_options(parser, where: str = '', ddim_where: str | None = None) -> None:
    """--execute-ticks and --ddim-steps: policy_node's execute_ticks and ddim_steps, for the
    commands that run a checkpoint in closed loop. ``where``: what they apply to, if not all;
    ``ddim_where``: what --ddim-steps applies to, if not that."""
    parser.add_argument('--execute-ticks', type=int, metavar='N',
                        help=f'{where}ticks each chunk is followed before the next replaces it '
                        '(policy_node\'s execute_ticks; default: its default)')
    ddim_where = where if ddim_where is None else ddim_where
    parser.add_argument('--ddim-steps', type=int, metavar='N',
                        help=f'{ddim_where}DDIM steps per action chunk (policy_node\'s '
                        'ddim_steps; default: the checkpoint\'s)')


def add_torch_threads(parser) -> None:
    """--torch-threads: torch's intra-op threads in this process, for the commands that run a
    checkpoint here."""
    parser.add_argument('--torch-threads', type=int, default=1, metavar='N',
                        help='torch intra-op threads in this process (default 1, as '
                        'policy_node\'s torch_threads: on 2 cores the tiny model ticked slower '
                        'with 2 than with 1 even alone, and beside other jobs an evaluation '
                        'with 2 ran about 14 times slower; BENCHMARKS.md, twelfth and '
                        'forty-first attempts)')


def _use_torch_threads(args: argparse.Namespace) -> bool:
    """Apply --torch-threads where the command has it; False (reported) if it is below 1."""
    threads = getattr(args, 'torch_threads', None)
    if threads is None:
        return True
    if threads < 1:
        print(f'remem-vla {args.command}: --torch-threads must be >= 1, got {threads}',
              file=sys.stderr)
        return False
    import torch
    torch.set_num_threads(threads)
    return True


def _perturbation(args: argparse.Namespace, command: str, can_perturb: bool = True):
    """The --perturb-* flags as a Perturbation; None without them; False (reported) if they are
    invalid or the recording cannot perturb (``can_perturb``)."""
    from remem_vla_ros.sim.perturbation import Perturbation
    given = {name: value for name, value in (('rate_hz', args.perturb_rate),
                                             ('size_rad', args.perturb_size),
                                             ('recover_s', args.perturb_recover_s))
             if value is not None}
    if not given:
        return None
    if not can_perturb:
        print(f'remem-vla {command}: --perturb-* needs --mode fast (the expert is perturbed '
              'on the simulated clock)', file=sys.stderr)
        return False
    try:
        return Perturbation(**given)
    except ValueError as error:
        print(f'remem-vla {command}: {error}', file=sys.stderr)
        return False


def add_schedule_phase(parser: argparse.ArgumentParser) -> None:
    # sim.evaluation.SCHEDULE_PHASES, not imported for --help (it loads the kinematics).
    parser.add_argument('--schedule-phase', choices=('locked', 'random'),
                        help='locked (default), every episode\'s chunk schedule starts at its '
                        'first tick; random, the first chunk is followed 0 to execute_ticks - 1 '
                        'ticks fewer (drawn from the seed; in ros mode policy_node\'s '
                        'draw_schedule_phase draws the same), so that where the re-plans fall '
                        'cannot tell a policy its first decision from a later one')


def add_perturb_options(parser: argparse.ArgumentParser, where: str) -> None:
    """--perturb-rate/-size/-recover-s (read back by _perturbation)."""
    from remem_vla_ros.sim.perturbation import ATTEMPTS, Perturbation
    default = Perturbation()
    group = parser.add_argument_group(
        f'perturbed demos ({where})',
        'Knock the expert off its path at random moments; it steers back, so the demos show '
        'the way back from where a drifting policy ends up (DART). Giving any of these '
        'turns perturbations on, the others keep their defaults. A perturbed episode the '
        f'expert fails is played again with other draws (up to {ATTEMPTS} times).')
    group.add_argument('--perturb-rate', type=float, metavar='HZ',
                       help='perturbations per second, a Poisson process (default '
                       f'{default.rate_hz})')
    group.add_argument('--perturb-size', type=float, metavar='RAD',
                       help='standard deviation of one on each of the base, shoulder and '
                       f'elbow joints (default {default.size_rad} rad, about 1.5 cm at the tip; '
                       'at most 0.1)')
    group.add_argument('--perturb-recover-s', type=float, metavar='S',
                       help='time constant of the return to the path (default '
                       f'{default.recover_s} s)')


def _gen_demos(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    options = _task_options(args, 'gen-demos')
    if options is None:
        return 2
    perturbation = _perturbation(args, 'gen-demos', can_perturb=args.mode == 'fast')
    if perturbation is False:
        return 2
    from remem_vla_ros.bag.profile import DEFAULT_IMAGE_FORMAT
    if args.image_format != DEFAULT_IMAGE_FORMAT and args.mode != 'fast':
        print('remem-vla gen-demos: --image-format is for --mode fast; --mode ros records '
              'raw sensor_msgs/Image, and bag2dataset --image-format picks how they are '
              'stored', file=sys.stderr)
        return 2
    if args.episodes < 1:
        print(f'remem-vla gen-demos: --episodes must be >= 1, got {args.episodes}',
              file=sys.stderr)
        return 2
    takeover = _takeover_source(args, perturbation)
    if takeover is False:
        return 2
    if args.balanced:
        from remem_vla_ros.sim.tasks.balanced import balanced_seeds
        try:
            seeds = balanced_seeds(args.task, args.episodes, args.seed, options=options)
        except ValueError as error:           # the options leave one answer only
            print(f'remem-vla gen-demos: --balanced: {error}', file=sys.stderr)
            return 2
    else:
        seeds = list(range(args.seed, args.seed + args.episodes))
    if args.mode == 'fast':
        from remem_vla_ros.sim.fast_demos import record_demos
        results = record_demos(args.task, seeds, Path(args.out), options,
                               progress=not args.no_progress, perturbation=perturbation,
                               image_format=args.image_format, takeover=takeover)
    else:
        from remem_vla_ros.ros.demo_recorder import generate
        results = generate(args.task, seeds, Path(args.out), options,
                           log_dir=Path(args.out), progress=not args.no_progress)
    succeeded = sum(r['success'] for r in results)
    if takeover is not None:
        # Failed takeovers write no bag (fast_demos.record_demo): what is there is usable.
        written = sum(r['bag'] is not None for r in results)
        print(json.dumps({'task': args.task, 'episodes': len(results),
                          'takeover_demos': written, 'skipped': len(results) - written,
                          'out': args.out}))
        return 0 if written else 1
    # Only --mode ros records in real time, where a stall of the machine can leave a stale bag.
    stale = [r['bag'] for r in results if r.get('recording_problems')]
    for bag in stale:
        print(f'remem-vla gen-demos: {bag} still has stale streams after its last '
              f'recording; bag2dataset will cut it (see gen_demos.json)', file=sys.stderr)
    print(json.dumps({'task': args.task, 'episodes': len(results), 'expert_success': succeeded,
                      'stale_bags': len(stale), 'out': args.out}))
    return 0 if succeeded == len(results) and not stale else 1


def _takeover_source(args: argparse.Namespace, perturbation):
    """--takeover and its control flags as a fast_demos.TakeoverSource (the checkpoint
    loaded); None without --takeover; False (reported) if they are invalid."""
    flags = [flag for flag, value in (('--takeover-delay', args.takeover_delay),
                                      ('--execute-ticks', args.execute_ticks),
                                      ('--ddim-steps', args.ddim_steps)) if value is not None]
    problem = None
    if not args.takeover:
        problem = f'{", ".join(flags)} set(s) how --takeover CHECKPOINT drives' if flags else None
    elif args.mode != 'fast':
        problem = '--takeover records in --mode fast only'
    elif perturbation is not None:
        problem = ("--takeover demos are not perturbed: the policy drives them off the "
                   "expert's path already")
    if problem is None and args.takeover:
        from remem_vla_ros.sim.takeover import Takeover, check_task
        try:
            check_task(args.task)
            takeover = Takeover(args.takeover_delay if args.takeover_delay is not None
                                else Takeover().max_delay_s)
        except ValueError as error:
            problem = str(error)
    if problem is not None:
        print(f'remem-vla gen-demos: {problem}', file=sys.stderr)
        return False
    if not args.takeover:
        return None
    if not _execute_ticks_valid(args, 'gen-demos') or \
            not _ddim_steps_valid(args, 'gen-demos', args.takeover):
        return False
    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.model.checkpoint import CheckpointError
    from remem_vla_ros.sim.fast_demos import TakeoverSource
    try:
        runner = PolicyRunner(args.takeover, ddim_steps=args.ddim_steps or 0)
    except (CheckpointError, OSError, ValueError) as error:
        print(f'remem-vla gen-demos: cannot load --takeover {args.takeover}: {error}',
              file=sys.stderr)
        return False
    return TakeoverSource(runner, takeover, args.execute_ticks)


def _eval(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from remem_vla_ros.sim.evaluation import evaluate, plot_outcomes
    if (args.policy == 'checkpoint') != bool(args.checkpoint):
        print('remem-vla eval: give --checkpoint DIR, or --policy '
              'expert|memoryless-oracle|expert-chunks', file=sys.stderr)
        return 2
    # Fast mode's plays of real time: flag, value, its check, what it allows, why not in ros.
    emulations = (
        ('--command-latency', args.command_latency, lambda v: v >= 0, 'S >= 0',
         'the latency is the real one'),
        ('--frame-age', args.frame_age, lambda v: 0 <= v < 0.1, 'S in [0, 0.1)',
         'the frames are as old as the graph makes them'))
    follows_chunks = args.policy in ('checkpoint', 'expert-chunks')    # the scripted do not
    for flag, value, valid, allowed, real in emulations:
        if value is not None and (args.mode == 'ros' or not valid(value) or not follows_chunks):
            print(f'remem-vla eval: {flag} {allowed} is for a checkpoint or expert-chunks in '
                  f'--mode fast (in ros mode {real})', file=sys.stderr)
            return 2
    if args.schedule_phase is not None and not follows_chunks:
        print(f'remem-vla eval: --schedule-phase is for a checkpoint or expert-chunks (the '
              f'scripted {args.policy} follows no chunk schedule)', file=sys.stderr)
        return 2
    if args.stamp_trajectories is not None and (args.mode != 'ros'
                                                or args.policy != 'checkpoint'):
        print('remem-vla eval: --[no-]stamp-trajectories sets policy_node\'s parameter: a '
              'checkpoint in --mode ros', file=sys.stderr)
        return 2
    if args.policy == 'expert-chunks' and args.mode == 'ros':
        print('remem-vla eval: --policy expert-chunks runs in --mode fast only', file=sys.stderr)
        return 2
    if args.jobs < 1 or (args.jobs > 1 and args.mode == 'ros'):
        print(f'remem-vla eval: --jobs N >= 1 plays fast-mode episodes side by side (ros mode '
              f'runs one graph in real time), got {args.jobs} in --mode {args.mode}',
              file=sys.stderr)
        return 2
    if not _execute_ticks_valid(args, 'eval') or not _ddim_steps_valid(args, 'eval'):
        return 2
    options = _task_options(args, 'eval')
    if options is None:
        return 2
    # Checked here: in ros mode policy_node loads it, in another process.
    if args.checkpoint and not _checkpoint_readable(args.checkpoint, 'eval'):
        return 1
    if args.mode == 'ros':
        from remem_vla_ros.ros.graph_evaluation import evaluate_ros as run
        extra = {'stamp_trajectories': args.stamp_trajectories}
    else:
        run = evaluate
        extra = {'command_latency_s': args.command_latency or 0.0,
                 'frame_age_s': args.frame_age or 0.0, 'pair_by_stamp': args.pair_by_stamp,
                 'jobs': args.jobs}
    extra['schedule_phase'] = args.schedule_phase or 'locked'
    result = run(args.task, args.episodes, args.policy, args.seed, options, args.checkpoint,
                 progress=not args.no_progress, max_duration_s=args.max_duration,
                 execute_ticks=args.execute_ticks, ddim_steps=args.ddim_steps,
                 timelines=Path(args.timeline) if args.timeline else None, **extra)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + '\n')
        plot_outcomes(result, Path(args.json).with_suffix('.png'))
    print(json.dumps({k: result[k] for k in ('task', 'policy', 'mode', 'episodes',
                                             'success_rate', 'ci95', 'chance', 'by_answer',
                                             'by_progress')}))
    return 0


def _per_task_options(args: argparse.Namespace, command: str) -> dict | None:
    """--task-option TASK:KEY=VALUE items as {task: {key: value}}, checked against the task
    and --tasks before any work; None, after one line on stderr, if one is bad."""
    items: dict[str, list[str]] = {}
    for item in args.task_option:
        task, sep, option = item.partition(':')
        if not sep or task not in args.tasks:
            print(f'remem-vla {command}: --task-option {item!r} is not TASK:KEY=VALUE with TASK '
                  f'one of --tasks ({" ".join(args.tasks)})', file=sys.stderr)
            return None
        items.setdefault(task, []).append(option)
    options = {}
    for task, given in items.items():
        options[task] = _checked_options(task, given, 0, command)
        if options[task] is None:
            return None
    return options


def _key_values(items: list[str], flag: str, command: str) -> dict[str, object] | None:
    """KEY=VALUE items as a dict, each value read as YAML (40, 0.3, true); None, reported,
    for an item that is not KEY=VALUE."""
    import yaml
    values = {}
    for item in items:
        key, sep, value = item.partition('=')
        if not sep or not key:
            print(f'remem-vla {command}: {flag} {item!r} is not KEY=VALUE', file=sys.stderr)
            return None
        values[key] = yaml.safe_load(value)
    return values


def _ablation(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from remem_vla_ros.experiments.ablation import run
    perturbation = _perturbation(args, 'ablation')
    if perturbation is False:
        return 2
    task_options = _per_task_options(args, 'ablation')
    if task_options is None:
        return 2
    if not _execute_ticks_valid(args, 'ablation'):
        return 2
    if not _ddim_steps_valid(args, 'ablation'):
        return 2
    if args.jobs < 1:
        print(f'remem-vla ablation: --jobs must be >= 1, got {args.jobs}', file=sys.stderr)
        return 2
    pretrain_options = _key_values(args.pretrain_option, '--pretrain-option', 'ablation')
    if pretrain_options is None:
        return 2
    try:
        summary = run(Path(args.out), args.tasks, args.variants, args.demos, args.steps,
                      args.eval_episodes, args.ros_episodes, args.train_option,
                      progress=not args.no_progress, backbone_steps=args.backbone_steps,
                      execute_ticks=args.execute_ticks, perturbation=perturbation,
                      image_format=args.image_format, balanced=args.balanced,
                      ddim_steps=args.ddim_steps, task_options=task_options, jobs=args.jobs,
                      pretrain_options=pretrain_options,
                      schedule_phase=args.schedule_phase or 'locked')
    except (RuntimeError, ValueError) as error:
        print(f'remem-vla ablation: {error}', file=sys.stderr)
        return 1
    print((Path(args.out) / 'table.md').read_text())
    print(json.dumps({k: summary[k] for k in ('total_seconds', 'train_seconds')}))
    return 0


def _pretrain_backbone(args: argparse.Namespace) -> int:
    import json

    import yaml

    from remem_vla_ros.model.config import ConfigError, preset
    from remem_vla_ros.training.backbone_pretraining import pretrain
    from remem_vla_ros.training.pretrain_config import PretrainConfig, PretrainError
    try:
        overrides = {}
        for item in args.model_option:
            key, sep, value = item.partition('=')
            if not sep:
                raise ConfigError(f'--model-option {item!r} is not key=value')
            overrides[key] = yaml.safe_load(value)
        policy_config = preset(args.preset).replace(**overrides)
        config = PretrainConfig(steps=args.steps, batch_size=args.batch_size, lr=args.lr,
                                frames=args.frames, seed=args.seed,
                                opening_frames=args.opening_frames,
                                opening_share=args.opening_share,
                                plateau_loss=args.plateau_loss,
                                carry_ramp=args.carry_ramp, carry_steps=args.carry_steps,
                                carry_beta=args.carry_beta, text_weight=args.text_weight)
        record = pretrain(args.dataset, args.out, policy_config, config,
                          progress=not args.no_progress)
    except (ConfigError, PretrainError, FileNotFoundError) as error:
        print(f'remem-vla pretrain-backbone: {error}', file=sys.stderr)
        return 1
    print(json.dumps({k: record[k] for k in ('image_sensitivity', 'final_loss', 'seconds')}))
    print(f'train on it with model.backbone.pretrained={args.out}')
    return 0


def _probe(args: argparse.Namespace) -> int:
    import json

    from remem_vla_ros.experiments.pad_probe import SHOWN, VARIED, backbone_probe, probe
    from remem_vla_ros.experiments.readout_probe import plot_curve, readout_probe
    from remem_vla_ros.model.checkpoint import CheckpointError
    if args.decision_tick is None and args.closed_loop:
        print('remem-vla probe: --closed-loop needs --decision-tick T (the tick it compares)',
              file=sys.stderr)
        return 2
    if args.backbone and args.decision_tick is not None:
        print('remem-vla probe: --backbone is the first-frame probe\'s; the read-out probe at '
              '--decision-tick needs a policy --checkpoint', file=sys.stderr)
        return 2
    if args.decision_tick is None and (args.curve or args.curve_plot):
        print('remem-vla probe: --curve and --curve-plot need --decision-tick T (the curve '
              'ends there)', file=sys.stderr)
        return 2
    if args.curve_plot and not args.curve:
        print('remem-vla probe: --curve-plot draws the --curve ticks: give them',
              file=sys.stderr)
        return 2
    if args.decision_tick is not None and args.vary != 'start_pad':
        print('remem-vla probe: --vary is the first-frame probe\'s; the read-out probe at '
              '--decision-tick reads every label of its task', file=sys.stderr)
        return 2
    first_frame_tasks = VARIED[args.vary][1]
    if args.decision_tick is None and args.task not in first_frame_tasks:
        print(f'remem-vla probe: the first-frame probe varying {args.vary} is for '
              f'{" and ".join(first_frame_tasks)} ({SHOWN[args.vary]}); give --decision-tick T '
              f'for the read-out probe on {args.task}', file=sys.stderr)
        return 2
    if not _execute_ticks_valid(args, 'probe') or not _ddim_steps_valid(args, 'probe'):
        return 2
    options = _checked_options(args.task, args.task_option, args.seed, 'probe')
    if options is None:
        return 2
    try:
        if args.backbone:
            report = backbone_probe(args.backbone, args.seed, args.task, options, args.vary)
        elif args.decision_tick is None:
            report = probe(args.checkpoint, args.seed, args.draws, args.task, options,
                           args.vary)
        else:
            report = readout_probe(args.checkpoint, args.decision_tick, args.per_answer,
                                   args.seed, progress=not args.no_progress,
                                   closed_loop=args.closed_loop,
                                   closed_loop_seed=args.closed_loop_seed,
                                   execute_ticks=args.execute_ticks,
                                   ddim_steps=args.ddim_steps or 0, task=args.task,
                                   options=options, curve_ticks=tuple(args.curve or ()))
    except (CheckpointError, ValueError) as error:
        print(f'remem-vla probe: {error}', file=sys.stderr)
        return 1
    if args.curve_plot:
        plot_curve(report, args.curve_plot)
    print(json.dumps(report, indent=2))
    return 0


def _open_loop(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from remem_vla_ros.data.dataset import LeRobotDataset
    from remem_vla_ros.data.lerobot import DatasetError
    from remem_vla_ros.experiments.open_loop import open_loop, plot_open_loop
    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.model.checkpoint import CheckpointError
    if not _ddim_steps_valid(args, 'open-loop'):
        return 1
    if args.curve:
        return _learning_curve(args)
    try:
        dataset = LeRobotDataset(args.dataset)
        runner = PolicyRunner(args.checkpoint, ddim_steps=args.ddim_steps or 0)
        report, ticks = open_loop(runner, dataset, args.episodes, args.rows,
                                  progress=not args.no_progress,
                                  ticks=tuple(args.ticks) if args.ticks else None,
                                  hit_radius_m=args.hit_radius / 100)
    except (CheckpointError, DatasetError, ValueError) as error:
        print(f'remem-vla open-loop: {error}', file=sys.stderr)
        return 1
    print(json.dumps(report['rows'], indent=2))
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({'checkpoint': args.checkpoint, 'dataset': args.dataset,
                                    'ddim_steps': runner.ddim_steps, **report}, indent=2)
                        + '\n')
        plot_open_loop(ticks, dataset.fps, path.with_suffix('.png'))
    return 0


def _learning_curve(args: argparse.Namespace) -> int:
    """open-loop --curve: the report per intermediate checkpoint of a training run."""
    import json
    from pathlib import Path

    from remem_vla_ros.data.dataset import LeRobotDataset
    from remem_vla_ros.data.lerobot import DatasetError
    from remem_vla_ros.experiments.open_loop import learning_curve, plot_learning_curve
    from remem_vla_ros.model.checkpoint import CheckpointError
    try:
        curve = learning_curve(Path(args.checkpoint), LeRobotDataset(args.dataset),
                               args.episodes, args.rows, progress=not args.no_progress,
                               ticks=tuple(args.ticks) if args.ticks else None,
                               hit_radius_m=args.hit_radius / 100,
                               ddim_steps=args.ddim_steps or 0)
    except (CheckpointError, DatasetError, ValueError) as error:
        print(f'remem-vla open-loop: {error}', file=sys.stderr)
        return 1
    print(json.dumps([{'step': p['step'], 'rows': p['rows']} for p in curve], indent=2))
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({'run': args.checkpoint, 'dataset': args.dataset,
                                    'episodes': args.episodes, 'ticks': args.ticks,
                                    'hit_radius_cm': args.hit_radius,
                                    'ddim_steps': args.ddim_steps, 'curve': curve}, indent=2)
                        + '\n')
        plot_learning_curve(curve, args.hit_radius, path.with_suffix('.png'))
    return 0


def _inspect(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from remem_vla_ros.experiments.inspect_memory import inspect
    options = _task_options(args, 'inspect')
    if options is None:
        return 2
    if not (_execute_ticks_valid(args, 'inspect') and _ddim_steps_valid(args, 'inspect')):
        return 2
    if not _checkpoint_readable(args.checkpoint, 'inspect'):
        return 1
    report = inspect(args.checkpoint, args.task, args.seed, Path(args.out), options,
                     args.max_duration, execute_ticks=args.execute_ticks,
                     ddim_steps=args.ddim_steps or 0)
    print(json.dumps({k: report.get(k) for k in ('task', 'seed', 'success', 'cause',
                                                 'pop_mean_abs_error')}))
    return 0


def _docs(args: argparse.Namespace) -> int:
    from remem_vla_ros.cli.docs import update_readme
    return update_readme(args.write, check=args.check)


def build_parser() -> argparse.ArgumentParser:
    from remem_vla_ros.sim.tasks import task_options_help, TASKS    # numpy only
    from remem_vla_ros.training.pretrain_config import PretrainConfig    # stdlib only
    from remem_vla_ros.bag.profile import DEFAULT_IMAGE_FORMAT, IMAGE_FORMATS    # yaml only
    options_help = 'Options per task: ' + '; '.join(task_options_help().splitlines())

    def add_task_options(command: argparse.ArgumentParser) -> None:
        command.add_argument('--task-option', action='append', default=[], metavar='KEY=VALUE',
                             help='task parameter, repeatable (e.g. start_pad=left); unset ones '
                             'are drawn from each episode\'s seed. ' + options_help)
    parser = argparse.ArgumentParser(
        prog='remem-vla',
        description='ReMem-VLA on a UR5 with ROS 2 Jazzy: tools around the policy.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    from remem_vla_ros.experiments import memory_demo
    demo = sub.add_parser(
        'demo', help='the closed-loop memory demo through the real ROS graph',
        description='Start mock_arm_node, sim_scene_node and policy_node (with the committed '
                    'small checkpoint) in a private ROS domain on loopback, run episodes of '
                    'the memory tasks in real time, print success per task, and write '
                    'OUT/demo.png and an image strip per episode in OUT/strips/. The defaults '
                    'are those of the committed checkpoint (its RECIPE.md): the tasks it was '
                    'trained on, the execute_ticks it was evaluated with, and 5 DDIM steps '
                    '(a 10 Hz tick on 2 CPU cores).')
    demo.add_argument('--checkpoint', default=memory_demo.DEFAULT_CHECKPOINT,
                      help=f'checkpoint directory (default {memory_demo.DEFAULT_CHECKPOINT})')
    demo.add_argument('--tasks', nargs='+', default=list(memory_demo.DEFAULT_TASKS),
                      choices=TASKS, metavar='TASK',
                      help=f'tasks (default: {" ".join(memory_demo.DEFAULT_TASKS)})')
    demo.add_argument('--episodes', type=int, default=memory_demo.DEFAULT_EPISODES,
                      help=f'episodes per task ({memory_demo.DEFAULT_EPISODES})')
    ticks = memory_demo.DEFAULT_EXECUTE_TICKS
    demo.add_argument('--execute-ticks', type=int, metavar='N', default=ticks,
                      help='ticks each chunk is followed before the next replaces it '
                      f'(policy_node\'s execute_ticks; default {ticks})')
    steps = memory_demo.DEFAULT_DDIM_STEPS
    demo.add_argument('--ddim-steps', type=int, metavar='N', default=steps,
                      help=f'DDIM steps per action chunk (policy_node\'s ddim_steps; default '
                      f'{steps}, where the committed checkpoint ticks at 10 Hz on 2 CPU cores)')
    stamped = memory_demo.DEFAULT_STAMP_TRAJECTORIES
    demo.add_argument('--stamp-trajectories', action=argparse.BooleanOptionalAction,
                      default=stamped,
                      help='policy_node\'s smoothing.stamp_trajectories: the arm runs each '
                      'trajectory on the schedule it was planned on, as with a UR driver on '
                      f'the policy\'s machine (default {"on" if stamped else "off"})')
    demo.add_argument('--task-option', action='append', default=[], metavar='TASK:KEY=VALUE',
                      help='a task option the task\'s episodes are played with, repeatable '
                      '(e.g. visual:order=red,green,yellow for checkpoints/tiny-memory-visual, '
                      'trained with that block order)')
    demo.add_argument('--out', default='demo', help='output directory (demo)')
    demo.add_argument('--no-progress', action='store_true', help='no progress bars')
    demo.set_defaults(func=_demo)

    arm_demo = sub.add_parser(
        'arm-demo', help='drive the mock UR5 with a scripted trajectory stream',
        description='Start mock_arm_node, drive it with a scripted 10 Hz trajectory client and '
                    'print tracking error and rates. Runs in a private ROS domain on loopback.')
    arm_demo.add_argument('--duration', type=float, default=8.0,
                          help='seconds of motion (default 8)')
    arm_demo.add_argument('--rate', type=float, default=125.0,
                          help='mock arm control rate, Hz (default 125)')
    arm_demo.set_defaults(func=_arm_demo)

    bench = sub.add_parser('bench', help='benchmarks that print JSON')
    bench_sub = bench.add_subparsers(dest='benchmark', required=True, metavar='BENCHMARK')
    mock_arm = bench_sub.add_parser(
        'mock-arm', help='mock arm /joint_states period jitter and CPU use',
        description='Start mock_arm_node at each rate, record /joint_states for DURATION s, '
                    'print one JSON object: period jitter p50/p99 and CPU use per node.')
    mock_arm.add_argument('--rate', type=float, nargs='+', default=[125.0, 500.0],
                          help='control rates to measure, Hz (default 125 500)')
    mock_arm.add_argument('--duration', type=float, default=20.0,
                          help='seconds per rate (default 20)')
    mock_arm.set_defaults(func=_bench)
    model = bench_sub.add_parser(
        'model', help='per-tick latency and training-step time of a model preset',
        description='Build the preset, run TICKS inference ticks (two camera views, backbone, '
                    'memory, connector, DDIM, POP image) and time the parts, then time training '
                    'steps with and without the prompt KV cache. Prints one JSON object.')
    model.add_argument('--preset', default='tiny', help='model preset (default tiny)')
    model.add_argument('--device', default='cpu', help='torch device (default cpu)')
    model.add_argument('--random-weights', action='store_true',
                       help='qwen3vl presets: random weights of the real shape, no download')
    model.add_argument('--ticks', type=int, default=100, help='timed ticks (default 100)')
    model.add_argument('--warmup', type=int, default=10, help='untimed ticks first (default 10)')
    model.add_argument('--train-batch', type=int, default=8,
                       help='batch of the timed training steps (default 8)')
    model.add_argument('--train-steps', type=int, default=30,
                       help='timed training steps per variant, 0 to skip (default 30)')
    model.add_argument('--camera-size', type=int, default=256,
                       help='side of the square camera images fed in (default 256)')
    model.add_argument('--no-pop', action='store_true',
                       help='do not decode the POP image each tick (policy_node does not)')
    model.set_defaults(func=_bench_model)
    node = bench_sub.add_parser(
        'policy-node', help='policy_node tick latency split, node overhead and a soak',
        description='Run mock_arm_node and policy_node (tiny checkpoint, random weights) fed '
                    'by two 256x256 cameras at 30 Hz; after 10 s of warm-up read its '
                    'diagnostics and RSS for DURATION s. Prints JSON. A soak is --duration 600.')
    node.add_argument('--duration', type=float, default=60.0, help='seconds measured (60)')
    node.add_argument('--preset', default='tiny', help='model preset (tiny)')
    node.set_defaults(func=_bench_policy_node)
    sim = bench_sub.add_parser(
        'sim', help='render time per frame pair and fast-mode episodes per minute',
        description='Time rendering both cameras, and fast-mode closed-loop episodes for the '
                    'scripted expert and a tiny-preset checkpoint. Prints JSON.')
    sim.add_argument('--task', default='spatial', help='task (spatial)')
    sim.add_argument('--episodes', type=int, default=5, help='expert episodes timed (5)')
    sim.set_defaults(func=_bench_sim)
    throughput = bench_sub.add_parser(
        'bag2dataset', help='conversion speed against the raw read+decode bound, and RSS',
        description='Write synthetic bags (two 30 Hz cameras, 125 Hz joint states), time the '
                    'raw read+decode bound and the conversion on the same bag, the speed-up '
                    'with workers, and peak RSS for a bag and a 4x longer one. Prints JSON.')
    throughput.add_argument('--duration', type=float, default=20.0,
                            help='seconds per bag (default 20)')
    throughput.add_argument('--width', type=int, default=640, help='camera width (640)')
    throughput.add_argument('--height', type=int, default=480, help='camera height (480)')
    throughput.add_argument('--raw', action='store_true',
                            help='raw rgb8 Image instead of JPEG CompressedImage')
    throughput.add_argument('--bags', type=int, default=4, help='bags for the worker runs (4)')
    throughput.add_argument('--workers', type=int, default=2, help='parallel workers (2)')
    throughput.set_defaults(func=_bench_bag2dataset)

    convert = sub.add_parser('bag2dataset', add_help=False,
                             help='rosbag2 recordings to a LeRobot v3.0 dataset (see --help)')
    convert.add_argument('args', nargs=argparse.REMAINDER)
    convert.set_defaults(func=_bag2dataset)

    train = sub.add_parser('train', add_help=False,
                           help='train ReMem-VLA with slot streaming (see --help)')
    train.add_argument('args', nargs=argparse.REMAINDER)
    train.set_defaults(func=_train)

    demos = sub.add_parser(
        'gen-demos', help='record scripted expert demos as rosbag2 MCAP through the real nodes',
        description='Start mock_arm_node and sim_scene_node, let the scripted expert drive the '
                    'arm through the UR controller topics, and record cameras (30 Hz), '
                    '/joint_states (125 Hz), gripper commands and the instruction into one MCAP '
                    'bag per episode, in real time. bag2dataset converts them with its default '
                    'profile; an episode whose bag has a stale stretch (a stall of this '
                    'machine) is recorded again, up to 3 times. Exit status 1 if the expert '
                    'failed an episode or a bag stayed stale. --mode fast '
                    'records the same topics and rates on a simulated clock in-process '
                    '(cameras as JPEG CompressedImage, or PNG with --image-format png), about 10x '
                    'faster than real time.')
    demos.add_argument('--task', required=True, choices=TASKS, help='memory task')
    demos.add_argument('--episodes', type=int, required=True, help='number of episodes')
    demos.add_argument('--out', required=True, help='directory for the bags')
    demos.add_argument('--seed', type=int, default=0, help='seed of the first episode (0)')
    demos.add_argument('--balanced', action='store_true',
                       help='take seeds from --seed on in turns over the answers memory must '
                       'give (the expert\'s decisions: spatial\'s start pad), so each answer has '
                       'as many demos: 42 spatial demos start 14 times on every pad, where '
                       'seeds 0-39 start 19 right, 11 middle, 10 left. gen_demos.json lists '
                       'the seeds')
    demos.add_argument('--mode', default='ros', choices=('ros', 'fast'),
                       help='ros: through the real nodes in real time (default); fast: the '
                       'same core classes on a simulated clock')
    demos.add_argument('--image-format', default=DEFAULT_IMAGE_FORMAT, choices=IMAGE_FORMATS,
                       help='--mode fast: the cameras as JPEG q95 (default) or lossless PNG '
                       'CompressedImage; convert PNG bags with bag2dataset --image-format png '
                       'to train on the exact frames evaluation renders')
    add_task_options(demos)
    add_perturb_options(demos, '--mode fast')
    from remem_vla_ros.sim.takeover import DEFAULT_MAX_DELAY_S
    group = demos.add_argument_group(
        'takeover demos (DAgger; --mode fast)',
        'A checkpoint drives each episode; once the steps before the memory decision are done '
        '(spatial: the button pressed) the expert takes the arm from where the policy left it '
        'and finishes the task. The demos show the memory decision from the histories the '
        'policy makes, which plain demos never do. An episode the policy never brings to the '
        'takeover, or the expert cannot finish, writes no bag (gen_demos.json says why); '
        'exit status 1 only if none was written. Tasks: spatial. The bag records who drove '
        'on /intervention (std_msgs/Bool); bag2dataset marks the policy\'s frames '
        '(is_expert_action) and training gives them no action loss, as HG-DAgger does '
        '(BENCHMARKS.md, nineteenth attempt; unmasked, the eighteenth made the closed loop '
        'worse).')
    group.add_argument('--takeover', metavar='CHECKPOINT',
                       help='checkpoint directory that drives until the takeover')
    group.add_argument('--takeover-delay', type=float, metavar='S',
                       help='the expert takes over a random 0-S s after it could (drawn from '
                       f'the seed; default {DEFAULT_MAX_DELAY_S:g})')
    add_control_options(group, 'the checkpoint driving: ')
    demos.add_argument('--no-progress', action='store_true', help='no progress bar')
    add_torch_threads(demos)
    demos.set_defaults(func=_gen_demos)

    evaluate = sub.add_parser(
        'eval', help='closed-loop evaluation on a simulated memory task',
        description='Run closed-loop episodes (consecutive seeds) and report the success rate '
                    'with a 95 % Wilson interval and each episode\'s outcome and failure '
                    'cause, against the task\'s chance level (what a memoryless policy can '
                    'score). Mode fast: the same core classes as the ROS graph (mock arm JTC '
                    'emulation, scene, PolicyRunner + PolicyController) in-process on a '
                    'simulated clock. Mode ros: mock_arm_node, sim_scene_node and policy_node '
                    'as processes, driven through their services in real time. An episode '
                    'lasts as long as the expert\'s demo of it, and on a task that counts '
                    'actions (episodic) one action longer, so that a policy can do one too '
                    'many, unless --max-duration is given.')
    evaluate.add_argument('--checkpoint', help='checkpoint directory to evaluate')
    evaluate.add_argument('--policy', default='checkpoint',
                          choices=('checkpoint', 'expert', 'memoryless-oracle', 'expert-chunks'),
                          help='checkpoint (default), or the scripted expert / memoryless '
                          'oracle, or expert-chunks: the expert\'s plan as action chunks through '
                          'the controller a checkpoint goes through (the best a checkpoint can '
                          'do with these control settings; fast mode)')
    evaluate.add_argument('--task', required=True, choices=TASKS, help='memory task')
    evaluate.add_argument('--episodes', type=int, default=20, help='episodes (20)')
    evaluate.add_argument('--mode', default='fast', choices=('fast', 'ros'),
                          help='fast (in-process, simulated clock; default) or ros (processes, '
                          'real time)')
    evaluate.add_argument('--max-duration', type=float, metavar='S',
                          help='seconds per checkpoint episode (default: the demo\'s length, '
                          'and on episodic one push more)')
    add_control_options(evaluate)
    add_torch_threads(evaluate)
    evaluate.add_argument('--command-latency', type=float, metavar='S',
                          help='fast mode: each tick\'s commands reach the arm S s after its '
                          'observation, as policy_node\'s do after its forward pass in real '
                          'time (see policy_node\'s tick_ms on /diagnostics; default 0)')
    evaluate.add_argument('--frame-age', type=float, metavar='S',
                          help='fast mode: each tick\'s frames were captured S s before it, '
                          'in [0, 0.1), as a camera\'s reach policy_node (see its '
                          'frame_age_ms.* on /diagnostics; default 0: rendered at the tick)')
    evaluate.add_argument('--pair-by-stamp', action=argparse.BooleanOptionalAction,
                          default=True,
                          help='with --frame-age: give the model the arm\'s state of the '
                          'frames\' capture and keep the chunk on its clock, as policy_node\'s '
                          'observation.pair_by_stamp (default); --no-pair-by-stamp: the newest '
                          'state')
    add_schedule_phase(evaluate)
    evaluate.add_argument('--stamp-trajectories', action=argparse.BooleanOptionalAction,
                          default=None,
                          help='ros mode: policy_node\'s smoothing.stamp_trajectories (the '
                          'arm runs each trajectory on the schedule it was planned on, not from '
                          'its receipt; default: the node\'s default, off)')
    evaluate.add_argument('--seed', type=int, default=0, help='first seed (0)')
    add_task_options(evaluate)
    evaluate.add_argument('--json', metavar='OUT', help='write the full result here (and a '
                          'plot next to it, .png)')
    evaluate.add_argument('--timeline', metavar='DIR',
                          help='write each episode\'s timeline to DIR/<task>_<seed>.json and a '
                          'plot (.png): the fingertip, the gripper, and every grasp, release, '
                          'press and touch with where it happened (compare a fast and a ros '
                          'episode of one seed)')
    evaluate.add_argument('--jobs', type=int, default=1, metavar='N',
                          help='fast mode: play the episodes side by side in N processes, '
                          'each on cores/N torch threads (default 1); the outcomes are the '
                          'same, as every episode draws its noise from its own seed')
    evaluate.add_argument('--no-progress', action='store_true', help='no progress bar')
    evaluate.set_defaults(func=_eval)

    from remem_vla_ros.experiments.ablation import VARIANTS
    ablation = sub.add_parser(
        'ablation', help='the paper\'s memory ablation on the simulated tasks, from nothing',
        description='Record expert demos of every task (simulated clock), convert them with '
                    'bag2dataset, pretrain the tiny backbone on their frames (self-supervised, '
                    'then frozen), train the tiny preset jointly on all tasks once per variant, '
                    'and evaluate each closed loop on unseen seeds (fast mode; the first '
                    'variant also in ros mode). Writes OUT/results.json, OUT/table.md and '
                    'OUT/ablation.png; rerunning with the same OUT resumes. Variants: '
                    + ', '.join(VARIANTS) + ' (dual-bX: the b sweep, evaluated on '
                    'long_horizon only when it is among the tasks; dual-memory-state: not the '
                    'paper\'s, the connector also reads the memory states; dual-pop5: not the '
                    'paper\'s, Past Observation Prediction weighted 5 instead of 0.5; '
                    'dual-input-norm: not the paper\'s, the backbone\'s rows standardised by '
                    'running statistics before the connector).')
    ablation.add_argument('--out', required=True, help='experiment directory')
    ablation.add_argument('--tasks', nargs='+', default=list(TASKS), choices=TASKS,
                          metavar='TASK', help='tasks (default: all six)')
    ablation.add_argument('--variants', nargs='+', default=['dual', 'none', 'frame', 'chunk',
                                                            'dual-ema-anchor', 'dual-no-pop'],
                          metavar='VARIANT', help='variants, trained in this order (default: '
                          'dual none frame chunk dual-ema-anchor dual-no-pop)')
    ablation.add_argument('--demos', type=int, default=100, help='demos per task (100)')
    ablation.add_argument('--steps', type=int, default=20000, help='training steps (20000)')
    ablation.add_argument('--eval-episodes', type=int, default=100,
                          help='fast-mode episodes per task and variant (100)')
    ablation.add_argument('--ros-episodes', type=int, default=5,
                          help='ros-mode episodes per task, first variant (5; 0 for none)')
    ablation.add_argument('--backbone-steps', type=int, default=PretrainConfig().steps,
                          help='self-supervised pretraining steps of the frozen tiny backbone, '
                               f'shared by all variants ({PretrainConfig().steps}; 0 = the '
                               'seeded random init, or the model.backbone.pretrained training '
                               'option\'s); its shape is the training options\', e.g. '
                               'model.backbone.width=128 with model.memory.width=128')
    ablation.add_argument('--pretrain-option', action='append', default=[],
                          metavar='KEY=VALUE',
                          help='a field of the backbone\'s pretraining recipe, repeatable, e.g. '
                               'opening_frames=40 with opening_share=0.3 (remem-vla '
                               'pretrain-backbone --help; its steps are --backbone-steps)')
    ablation.add_argument('--train-option', action='append', default=[], metavar='KEY=VALUE',
                          help='extra training override for every variant, repeatable')
    ablation.add_argument('--execute-ticks', type=int, metavar='N',
                          help='follow each executed chunk N policy ticks in every evaluation '
                               '(policy_node\'s execute_ticks; default: its default, 1)')
    ablation.add_argument('--ddim-steps', type=int, metavar='N',
                          help='DDIM steps per action chunk in every evaluation (policy_node\'s '
                               'ddim_steps; default: each checkpoint\'s sample_steps)')
    add_schedule_phase(ablation)
    add_perturb_options(ablation, 'the demos')
    ablation.add_argument('--image-format', default=DEFAULT_IMAGE_FORMAT, choices=IMAGE_FORMATS,
                          help='camera frames of the demos and the dataset: jpeg (q95, the '
                          'default) or png (lossless, the frames evaluation renders)')
    ablation.add_argument('--balanced', action='store_true',
                          help='demo seeds in turns over each task\'s answers, as gen-demos '
                          '--balanced: every answer gets as many demos')
    ablation.add_argument('--task-option', action='append', default=[],
                          metavar='TASK:KEY=VALUE',
                          help='a task option the task\'s demos and evaluations are all played '
                          'with, repeatable (e.g. visual:cue_s=10: the cue light stays on '
                          'through the decision, a control that needs no memory); the table '
                          'heads the task with it. ' + options_help)
    ablation.add_argument('--jobs', type=int, default=1, metavar='N',
                          help='variants trained and evaluated side by side, N at a time, each '
                          'in its own process on cores/N torch threads, without progress bars '
                          '(default 1: one after the other); one variant named trains on '
                          'cores/N threads and plays its evaluation episodes N at a time')
    ablation.add_argument('--no-progress', action='store_true', help='no progress bars')
    ablation.set_defaults(func=_ablation)

    pre = sub.add_parser(
        'pretrain-backbone', help='pretrain the tiny backbone self-supervised on a dataset\'s '
                                  'frames, to freeze it for training',
        description='Train the tiny preset\'s backbone (ViT + causal transformer) without '
                    'actions: trailing readout tokens must reconstruct both views from their '
                    'output alone and keep the vector they were fed (what memory feeds back). '
                    'Writes OUT/backbone.safetensors and OUT/pretrain.json (recipe, losses, '
                    'image sensitivity of the query outputs before and after). A seed whose '
                    'image loss is still at the mean frame\'s by step '
                    f'{PretrainConfig().plateau_step} (a blind backbone) is given up for the '
                    f'next, {PretrainConfig().restarts} times at most, and then it is an '
                    'error. Then train with model.backbone.pretrained=OUT; the backbone stays '
                    'frozen there.')
    pre.add_argument('--dataset', required=True, help='LeRobot v3.0 dataset directory')
    pre.add_argument('--out', required=True, help='output directory (must not hold weights)')
    pre.add_argument('--preset', default='tiny', help='model preset whose backbone, cameras '
                     'and image size to use (tiny)')
    pre.add_argument('--model-option', action='append', default=[], metavar='KEY=VALUE',
                     help='override of that preset, repeatable, e.g. backbone.patch_size=8 '
                     '(train with the same model.KEY=VALUE)')
    recipe = PretrainConfig()
    pre.add_argument('--steps', type=int, default=recipe.steps,
                     help=f'optimizer steps ({recipe.steps})')
    pre.add_argument('--batch-size', type=int, default=recipe.batch_size,
                     help=f'frames per step ({recipe.batch_size})')
    pre.add_argument('--lr', type=float, default=recipe.lr,
                     help=f'peak learning rate, cosine ({recipe.lr:g})')
    pre.add_argument('--frames', type=int, default=recipe.frames,
                     help=f'frames held in memory, spread over all episodes ({recipe.frames})')
    pre.add_argument('--opening-frames', type=int, default=recipe.opening_frames,
                     metavar='N', help='with --opening-share: the first N frames of every '
                     'episode, where a memory task shows what is to be remembered (the cue '
                     'light, the start pad)')
    pre.add_argument('--opening-share', type=float, default=recipe.opening_share,
                     metavar='F', help='the share of the frames held drawn from the episodes\' '
                     'openings (--opening-frames) instead of spread over them; 0 (default): '
                     'none')
    pre.add_argument('--plateau-loss', type=float, default=recipe.plateau_loss, metavar='L',
                     help='a seed whose image loss averages L or more over steps '
                     f'{recipe.plateau_step // 2}-{recipe.plateau_step} is given up '
                     f'({recipe.plateau_loss:g}; the mean frame is 1.0)')
    pre.add_argument('--carry-ramp', type=float, default=recipe.carry_ramp, metavar='F',
                     help='the share of the steps over which the carried vectors (what memory '
                     'feeds back) fade in from 0; fed at full scale from the start, most runs '
                     f'stayed at the mean frame ({recipe.carry_ramp:.2f}; 0: from the start)')
    pre.add_argument('--carry-steps', type=int, default=recipe.carry_steps, metavar='N',
                     help='passes per sample, each on a fresh frame and fed the EMA of the '
                     'last output and its input (--carry-beta), as memory writes follow each '
                     'other; each pass decodes what the first was fed, so the backbone keeps '
                     f'it over N writes ({recipe.carry_steps}: one write; N times the time)')
    pre.add_argument('--carry-beta', type=float, default=recipe.carry_beta, metavar='B',
                     help='the EMA weight b of those passes, the policy\'s memory.chunk_beta '
                     f'({recipe.carry_beta:g})')
    pre.add_argument('--text-weight', type=float, default=recipe.text_weight, metavar='W',
                     help='weight of the text objective, the readouts at the action queries '
                     'decoding the instruction, so that the frozen backbone shows what it says '
                     f'({recipe.text_weight:g}; 0: none, the readouts may ignore it)')
    pre.add_argument('--seed', type=int, default=recipe.seed, help=f'seed ({recipe.seed})')
    pre.add_argument('--no-progress', action='store_true', help='no progress bars')
    pre.set_defaults(func=_pretrain_backbone)

    probe = sub.add_parser(
        'probe', help='does the policy see the block? its first chunk per start pad',
        description='Render the first frame of --task (spatial, or long_horizon with its cue '
                    'and block order the seed\'s or the --task-option\'s) for each start pad '
                    '(only the block differs) and print JSON: how much the pads differ, '
                    'relative to the norm, in the backbone\'s outputs at the action queries, the '
                    'connector\'s action features and the action head\'s condition; and joint 0 '
                    'at the end of the first chunk per pad (mean and spread over noise draws) '
                    'beside the expert\'s. '
                    'between_pad_range_ratio 1 = the chunks separate the pads as the expert '
                    'does; 0 = the policy ignores where the block is. With --decision-tick T: '
                    'feed the policy perturbed expert episodes of --task (--per-answer of each '
                    'answer), teacher-forced, and print per label and stage (memory state, '
                    'backbone rows, connector, action condition) how often a linear read-out '
                    'fitted on the other episodes names the label at tick T (chance 1/3): '
                    'where the accuracy drops, the label is lost. Spatial: the label is the '
                    'start pad, and T = 135 is the return\'s decision (the arm rests at the '
                    'centre before it turns to the pad). Visual: the cue colour, the slot of '
                    'the block of that colour and the left block\'s colour (only the frame shows '
                    'it; scored on a balanced subset, episodes_scored), and T = 47 is the '
                    'touch\'s decision (the arm rests at READY, the light is dark; it leaves at '
                    '50). Long_horizon: the start pad and the cue (the chunk goes by the '
                    'cue; give the block order fixed, --task-option order=...), and T = 533 '
                    'is the touch\'s decision in the default 60 s (the go light is on, the arm '
                    'still at READY, 51 s after the light went dark). Sequential: the button '
                    'of the decision at or after T (next_button) '
                    'and of the one before (previous_button); the instruction names both, so '
                    'read chunk_end_joint0: does the chunk turn to the button to press, by '
                    'the episode or by the noise? With the default 0.5 s rests the '
                    'decisions are ticks 20, 65 and 110; with other rests a tick past the '
                    'last decision is refused with the decision ticks named. '
                    'chunk_end_joint0 also gives demo_per_value, where the fed episodes '
                    'themselves were a chunk later: a chunk that turns the right way and ends '
                    'short of it is shrunk towards the other answers. '
                    'With --closed-loop N '
                    'too: run N closed-loop episodes of the checkpoint (fast mode) and print, '
                    'per label and stage at tick T of the policy\'s own history, how often '
                    'the read-out fitted on the teacher-forced episodes names its label, and how '
                    'far its features lie from its label\'s teacher-forced ones (drift, in '
                    'distances between the labels\' centroids).')
    probed = probe.add_mutually_exclusive_group(required=True)
    probed.add_argument('--checkpoint', help='checkpoint directory')
    probed.add_argument('--backbone', metavar='DIR',
                        help='first-frame probe of a pretrain-backbone directory instead, before '
                        'any policy trains on it: the backbone rows alone, at a fresh policy\'s '
                        'queries (seed 0)')
    probe.add_argument('--seed', type=int, default=100_000, help='episode seed (100000)')
    probe.add_argument('--draws', type=int, default=8, help='noise draws per pad (8)')
    probe.add_argument('--vary', choices=('start_pad', 'cue', 'order'), default='start_pad',
                       help='first-frame probe: what its frames differ in (start_pad); cue '
                       '(visual, long_horizon): the cue light\'s colour, the pad held; order '
                       '(sequential): the instruction\'s button order, the frame the same. '
                       'Cue and order: stages and memory only')
    probe.add_argument('--decision-tick', type=int, metavar='T',
                       help='the read-out probe at policy tick T (10 Hz) instead')
    probe.add_argument('--task', choices=('spatial', 'visual', 'long_horizon', 'sequential'),
                       default='spatial',
                       help='the task (spatial); the first-frame probe takes spatial and '
                            'long_horizon (pads), visual and long_horizon (cue), sequential '
                            '(order); the read-out probe all four')
    probe.add_argument('--per-answer', '--per-pad', type=int, default=20, dest='per_answer',
                       help='read-out probe: episodes per answer, e.g. per start pad (20)')
    probe.add_argument('--curve', type=int, nargs='+', metavar='TICK',
                       help='read-out probe: the same read-outs at these earlier ticks too, '
                       'into the JSON\'s "curve": how long memory holds each label (e.g. '
                       'long_horizon: --curve 5 25 45 91 181 361)')
    probe.add_argument('--curve-plot', metavar='PNG',
                       help='read-out probe: draw the curve (accuracy per tick at the memory '
                       'states and the action condition, per label) into this file')
    probe.add_argument('--closed-loop', type=int, default=0, metavar='N',
                       help='read-out probe: also N closed-loop episodes (default 0)')
    probe.add_argument('--closed-loop-seed', type=int, default=100_000, metavar='S',
                       help='their first seed (100000, the evaluation\'s)')
    add_control_options(probe, '--closed-loop: ', ddim_where='--decision-tick: the '
                        'teacher-forced chunk (chunk_end_joint0) and --closed-loop: ')
    probe.add_argument('--task-option', action='append', default=[], metavar='KEY=VALUE',
                       help='a task option every probe episode is played with, repeatable, '
                            'e.g. cue_s=10 (visual: the light on through the decision); not the '
                            'ones the probe balances (start_pad; visual cue; long_horizon '
                            'both). Visual '
                            'order=red,green,yellow fixes the block order: the cue is then the '
                            'one label (as checkpoints/tiny-memory-visual was trained); '
                            'long_horizon takes it as its ablation was trained')
    probe.add_argument('--no-progress', action='store_true', help='no progress bars')
    add_torch_threads(probe)
    probe.set_defaults(func=_probe)

    from remem_vla_ros.experiments.open_loop import HIT_RADIUS_M, ROWS
    loop = sub.add_parser(
        'open-loop', help='how far the chunks are from recorded demos, the demo driving',
        description='Feed recorded episodes to the policy frame by frame (images and state; '
                    'memory follows the demo as in training) and compare each tick\'s chunk '
                    'with what the demo did next: per chunk row k (k + 1 frames ahead), the '
                    'fingertip distance (forward kinematics) to the demo\'s action at that '
                    'frame, mean / p90 / max in cm, the share within --hit-radius, and the '
                    'gripper rows\' agreement. Prints the rows as JSON. Closed loop adds '
                    'recovery from the policy\'s own errors; this measures prediction alone '
                    '(a grasp needs the tip within 3 cm).')
    loop.add_argument('--checkpoint', required=True, help='checkpoint directory (with '
                      '--curve: a training run\'s out directory)')
    loop.add_argument('--curve', action='store_true',
                      help='a learning curve: the report for every intermediate checkpoint '
                      'of the run (its checkpoints/step-*), printed per step; --json writes '
                      'them and a plot of hit share and mean tip error against the step')
    loop.add_argument('--dataset', required=True, help='LeRobot v3.0 dataset (e.g. the '
                      'training set)')
    loop.add_argument('--episodes', type=int, nargs='+', default=[0, 1], metavar='E',
                      help='episode indices (0 1)')
    loop.add_argument('--rows', type=int, nargs='+', default=list(ROWS), metavar='K',
                      help='chunk rows to report (' + ' '.join(map(str, ROWS)) + ')')
    loop.add_argument('--ticks', type=int, nargs=2, metavar=('FIRST', 'LAST'),
                      help='summarise only these ticks of each episode, both included (e.g. '
                      'visual: 35 47, at rest before the move; with --rows 29 this asks '
                      'whether the chunk already heads for the right block); default: all')
    loop.add_argument('--hit-radius', type=float, default=100 * HIT_RADIUS_M, metavar='CM',
                      help='hit_share counts the ticks whose tip error is below this '
                      f'({100 * HIT_RADIUS_M:g}, the grasp tolerance)')
    loop.add_argument('--ddim-steps', type=int, metavar='N', help='DDIM steps per chunk '
                      '(default: the checkpoint\'s; the ablation evaluates with 5)')
    loop.add_argument('--json', metavar='FILE', help='write the full report (per episode) '
                      'here and a plot of the error per tick beside it (.png)')
    loop.add_argument('--no-progress', action='store_true', help='no progress bar')
    add_torch_threads(loop)
    loop.set_defaults(func=_open_loop)

    inspect = sub.add_parser(
        'inspect', help='plots of what memory does in one closed-loop episode',
        description='Run one fast-mode episode with the checkpoint and record, per tick, the '
                    'row norms of both memory levels and how much each tick changed them, and '
                    'the Past Observation Prediction beside its target. Writes '
                    'OUT/memory.json, OUT/memory.png and OUT/pop.png.')
    inspect.add_argument('--checkpoint', required=True, help='checkpoint directory')
    inspect.add_argument('--task', required=True, choices=TASKS, help='memory task')
    inspect.add_argument('--seed', type=int, default=100_000, help='episode seed (100000)')
    add_task_options(inspect)
    inspect.add_argument('--max-duration', type=float, metavar='S',
                         help='seconds of episode (default: the demo\'s length, and on '
                         'episodic one push more)')
    add_control_options(inspect)
    add_torch_threads(inspect)
    inspect.add_argument('--out', default='inspect', help='output directory (inspect)')
    inspect.set_defaults(func=_inspect)

    docs = sub.add_parser('docs', help='regenerate the parameter tables in README.md')
    docs.add_argument('--write', default='README.md', help='file to update (default README.md)')
    docs.add_argument('--check', action='store_true',
                      help='exit 1 if the file is out of date instead of writing it')
    docs.set_defaults(func=_docs)
    return parser


# Subcommands with their own parser: everything after the name is theirs (argparse's REMAINDER
# would not pass on a leading --option).
PASSTHROUGH = {'bag2dataset': _bag2dataset, 'train': _train}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in PASSTHROUGH:
        return PASSTHROUGH[argv[0]](argparse.Namespace(args=argv[1:]))
    args = build_parser().parse_args(argv)
    if not _use_torch_threads(args):
        return 2
    return args.func(args)


if __name__ == '__main__':
    sys.exit(main())
