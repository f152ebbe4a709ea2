# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla ablation end to end at a toy scale: demos, one dataset, the pretrained backbone,
a training run per variant, closed-loop evaluation, the table; and a rerun resumes instead of
redoing."""
import json

import pytest
from fake_dataset import write_dataset

from remem_vla_ros.cli.main import main
from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.experiments.ablation import pretrain_backbone


def test_the_ablation_runs_from_nothing_and_resumes(tmp_path, capsys):
    args = ['ablation', '--out', str(tmp_path / 'x'), '--tasks', 'visual', 'temporal',
            '--variants', 'dual', 'none', '--demos', '2', '--steps', '4', '--eval-episodes',
            '1', '--ros-episodes', '0', '--train-option', 'batch_size=2',
            '--train-option', 'model.action_head.sample_steps=2', '--backbone-steps', '3',
            '--pretrain-option', 'carry_ramp=0.5', '--execute-ticks', '2', '--perturb-rate',
            '0.5', '--image-format', 'png', '--balanced', '--ddim-steps', '1', '--no-progress']
    assert main(args) == 0
    summary = json.loads((tmp_path / 'x/results.json').read_text())
    fast = summary['results']['fast']
    assert set(fast) == {'dual', 'none'} and set(fast['dual']) == {'visual', 'temporal'}
    assert fast['none']['visual']['episodes'] == 1
    # Every evaluation follows chunks as asked; the demos were perturbed as asked.
    assert summary['execute_ticks'] == 2 and fast['dual']['temporal']['execute_ticks'] == 2
    assert summary['ddim_steps'] == 1 and fast['none']['visual']['ddim_steps'] == 1
    demos = json.loads((tmp_path / 'x/bags/visual/gen_demos.json').read_text())
    assert summary['perturbation']['rate_hz'] == 0.5 and 'perturbations' in demos[0]
    assert summary['balanced']        # what the seeds are: the next test
    # The frames were recorded and stored lossless, as asked.
    stored = next(LeRobotDataset(tmp_path / 'x/dataset').frames(0, decode=False))
    assert summary['image_format'] == 'png'
    assert all(data[:8] == b'\x89PNG\r\n\x1a\n' for data in stored.images.values())
    # Evaluation seeds are not the demos' seeds.
    assert fast['dual']['visual']['outcomes'][0]['seed'] >= 100_000
    # The two variants differ in the model they trained.
    configs = [json.loads((tmp_path / f'x/runs/{v}/config.json').read_text())
               for v in ('dual', 'none')]
    assert configs[0] != configs[1]
    # Both train on the one backbone pretrained on the demos' frames.
    assert all(c['model']['backbone']['pretrained'] == str(tmp_path / 'x/backbone')
               for c in configs)
    recipe = json.loads((tmp_path / 'x/backbone/pretrain.json').read_text())['recipe']
    assert recipe['steps'] == 3 and recipe['carry_ramp'] == 0.5     # the pretrain option
    assert summary['pretrain_options'] == {'carry_ramp': 0.5}
    table = (tmp_path / 'x/table.md').read_text()
    assert '| dual |' in table and '| none |' in table and '| chance |' in table
    assert (tmp_path / 'x/ablation.png').stat().st_size > 0
    # A rerun finds every stage done: nothing is trained or evaluated again.
    before = (tmp_path / 'x/runs/dual/done.json').stat().st_mtime_ns
    assert main(args) == 0
    assert (tmp_path / 'x/runs/dual/done.json').stat().st_mtime_ns == before
    # Nor is a variant trained for other steps taken for one of the steps asked.
    more = list(args)
    more[more.index('--steps') + 1] = str(int(more[more.index('--steps') + 1]) + 1)
    assert main(more) == 1
    assert 'was trained for' in capsys.readouterr().err
    assert (tmp_path / 'x/runs/dual/done.json').stat().st_mtime_ns == before
    # The same directory with JPEG or consecutive seeds asked for is refused, not mixed.
    jpeg = [a for a in args if a not in ('--image-format', 'png')]
    assert main(jpeg) == 1
    assert 'holds png demos, not jpeg' in capsys.readouterr().err
    assert main([a for a in args if a != '--balanced']) == 1
    assert 'holds balanced demos, not consecutive-seed ones' in capsys.readouterr().err
    # Nor is the backbone pretrained with another recipe taken for the one asked.
    other_ramp = [a if a != 'carry_ramp=0.5' else 'carry_ramp=0.25' for a in args]
    assert main(other_ramp) == 1
    assert 'carry_ramp: 0.5 there, 0.25 now' in capsys.readouterr().err
    # Nor are evaluations with other DDIM steps taken for the ones asked.
    two_steps = [a if a != '1' or args[i - 1] != '--ddim-steps' else '2'
                 for i, a in enumerate(args)]
    assert main(two_steps) == 1
    assert "not {'execute_ticks': 2, 'ddim_steps': 2, 'options': {}, 'schedule_phase': " \
        "'locked'}" in capsys.readouterr().err
    # Nor are evaluations with the chunk schedule locked to each episode's start taken for
    # ones with its phase drawn.
    assert summary['schedule_phase'] == 'locked'
    assert fast['dual']['visual']['schedule_phase'] == 'locked'
    assert main([*args, '--schedule-phase', 'random']) == 1
    assert "'schedule_phase': 'random'}" in capsys.readouterr().err


def test_variants_side_by_side_train_and_evaluate_each_in_its_own_process(tmp_path, capsys):
    """--jobs 2: both variants train at once, each in a process on its share of the cores
    (one torch thread each on 2 cores), and the results are gathered as one after the other
    gathers them."""
    import os
    args = ['ablation', '--out', str(tmp_path / 'x'), '--tasks', 'visual', '--variants', 'dual',
            'none', '--demos', '2', '--steps', '2', '--eval-episodes', '1', '--ros-episodes',
            '0', '--train-option', 'batch_size=2', '--train-option',
            'model.action_head.sample_steps=2', '--backbone-steps', '0', '--execute-ticks', '2',
            '--ddim-steps', '1', '--jobs', '2', '--no-progress']
    assert main(args) == 0
    out = capsys.readouterr().out
    assert 'ablation: dual trained' in out and 'ablation: none trained' in out
    summary = json.loads((tmp_path / 'x/results.json').read_text())
    assert summary['jobs'] == 2 and list(summary['results']['fast']) == ['dual', 'none']
    assert set(summary['train_seconds']) == {'dual', 'none'}
    threads = max(1, len(os.sched_getaffinity(0)) // 2)
    for variant in ('dual', 'none'):
        done = json.loads((tmp_path / f'x/runs/{variant}/done.json').read_text())
        assert done['torch_threads'] == threads
        assert summary['results']['fast'][variant]['visual']['episodes'] == 1
    assert '| dual |' in (tmp_path / 'x/table.md').read_text()
    # One variant named with --jobs 2 trains in this process, on the same share of the cores,
    # whatever this process's torch was set to before.
    import torch
    before = torch.get_num_threads()
    one = [*args[:args.index('dual')], 'dual-no-pop', *args[args.index('none') + 1:]]
    try:
        torch.set_num_threads(threads + 1)
        assert main(one) == 0
    finally:
        torch.set_num_threads(before)
    done = json.loads((tmp_path / 'x/runs/dual-no-pop/done.json').read_text())
    assert done['torch_threads'] == threads
    # The rows the first call left join this call's table, after its own; its results.json
    # says which they are.
    summary = json.loads((tmp_path / 'x/results.json').read_text())
    assert list(summary['results']['fast']) == ['dual-no-pop', 'dual', 'none']
    assert summary['earlier_variants'] == {'fast': ['dual', 'none'], 'ros': []}
    assert summary['variants'] == ['dual-no-pop'] and set(summary['train_seconds']) == {
        'dual-no-pop', 'dual', 'none'}
    table = (tmp_path / 'x/table.md').read_text()
    assert all(f'| {v} |' in table for v in ('dual-no-pop', 'dual', 'none'))
    capsys.readouterr()
    # Rows trained for other steps, or evaluated otherwise, are not put beside this call's.
    longer = [*one[:one.index('dual-no-pop')], 'chunk', *one[one.index('dual-no-pop') + 1:]]
    longer[longer.index('--steps') + 1] = '3'
    assert main(longer) == 0
    assert 'ablation: dual (fast) is not in the table: trained for 2 steps, not 3' in \
        capsys.readouterr().out
    summary = json.loads((tmp_path / 'x/results.json').read_text())
    assert list(summary['results']['fast']) == ['chunk']
    assert '| dual |' not in (tmp_path / 'x/table.md').read_text()
    other_ddim = [*one[:one.index('dual-no-pop')], 'frame', *one[one.index('dual-no-pop') + 1:]]
    other_ddim[other_ddim.index('--ddim-steps') + 1] = '2'
    assert main(other_ddim) == 0
    assert 'ablation: none (fast) is not in the table: evaluated with other settings on ' \
        'visual' in capsys.readouterr().out
    assert list(json.loads((tmp_path / 'x/results.json').read_text())['results']['fast']) == [
        'frame']


def test_balanced_demos_take_the_seeds_in_turns_over_the_answers(tmp_path, monkeypatch):
    from remem_vla_ros.experiments import ablation
    from remem_vla_ros.sim import fast_demos

    asked = {}

    def record_demos(task, seeds, path, **kwargs):
        asked[task] = list(seeds)
        path.mkdir(parents=True)
        return [{'success': True}]

    monkeypatch.setattr(fast_demos, 'record_demos', record_demos)
    ablation.record(tmp_path / 'a', ['spatial'], 3, progress=False, balanced=True)
    ablation.record(tmp_path / 'b', ['temporal'], 3, progress=False)
    # Seeds 0-2 start on the right, middle, right pads; 11 is the first left start.
    assert asked == {'spatial': [0, 1, 11], 'temporal': [0, 1, 2]}
    assert json.loads((tmp_path / 'a/bags/spatial/done.json').read_text())['balanced']


def test_task_options_reach_the_demos_and_the_evaluations_and_are_not_mixed(tmp_path,
                                                                            monkeypatch):
    from remem_vla_ros.experiments import ablation
    from remem_vla_ros.sim import evaluation, fast_demos

    asked = {}

    def record_demos(task, seeds, path, options=None, **kwargs):
        asked['demos'] = (list(seeds), options)
        path.mkdir(parents=True)
        return [{'success': True}]

    def evaluate(task, episodes, policy, seed=0, options=None, **kwargs):
        asked['eval'] = options
        return {'success_rate': 0.5, 'ci95': [0.1, 0.9], 'episodes': episodes, 'chance': 1 / 3}

    monkeypatch.setattr(fast_demos, 'record_demos', record_demos)
    monkeypatch.setattr(evaluation, 'evaluate', evaluate)
    lit = {'visual': {'cue_s': 10}}
    ablation.record(tmp_path, ['visual'], 6, progress=False, balanced=True, task_options=lit)
    from remem_vla_ros.sim.tasks.balanced import balanced_seeds
    assert asked['demos'] == (balanced_seeds('visual', 6, options={'cue_s': 10}), {'cue_s': 10})
    assert json.loads((tmp_path / 'bags/visual/done.json').read_text())['options'] == \
        {'cue_s': 10}
    # The same OUT asked for other options (or none) is refused, not mixed.
    for other in ({}, {'visual': {'cue_s': 3}}):
        with pytest.raises(ValueError, match=r"holds demos with the task options \{'cue_s': "
                           r"10\}, not"):
            ablation.record(tmp_path, ['visual'], 6, progress=False, balanced=True,
                            task_options=other)
    result = ablation.evaluate(tmp_path, tmp_path / 'run', 'dual', 'visual', 2, 'fast', False,
                               options={'cue_s': 10})
    assert asked['eval'] == {'cue_s': 10} and result['options'] == {'cue_s': 10}
    with pytest.raises(ValueError, match="not {'execute_ticks': None, 'ddim_steps': None, "
                       "'options': {}, 'schedule_phase': 'locked'}"):
        ablation.evaluate(tmp_path, tmp_path / 'run', 'dual', 'visual', 2, 'fast', False)
    # The table names what the task was played with.
    text = ablation.table({'none': {'visual': result}}, ['visual'], 'fast', lit)
    assert text.splitlines()[0] == '| variant (fast) | visual cue_s=10 | average |'


@pytest.mark.parametrize('option, message', [
    ('cue_s=10', "'cue_s=10' is not TASK:KEY=VALUE with TASK one of --tasks (visual)"),
    ('spatial:start_pad=left', "not TASK:KEY=VALUE with TASK one of --tasks (visual)"),
    ('visual:cue_s=99', 'task option cue_s must be in [0.2, 10], got 99.0'),
    ('visual:colour=red', 'task visual has no option colour'),
    ('visual:cue_s', "'cue_s' is not key=value")])
def test_bad_ablation_task_options_are_refused_before_anything_is_recorded(tmp_path, capsys,
                                                                           option, message):
    assert main(['ablation', '--out', str(tmp_path / 'y'), '--tasks', 'visual',
                 '--task-option', option, '--no-progress']) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'y').exists()


@pytest.mark.parametrize('flags, message', [
    (['--execute-ticks', '0'], '--execute-ticks must be >= 1'),
    (['--perturb-size', '1'], 'perturbation size must be in [0, 0.1]'),
    (['--ddim-steps', '0'], '--ddim-steps must be >= 1'),
    (['--jobs', '0'], '--jobs must be >= 1, got 0')])
def test_bad_ablation_flags_are_refused_before_anything_is_recorded(tmp_path, capsys, flags,
                                                                    message):
    assert main(['ablation', '--out', str(tmp_path / 'y'), *flags, '--no-progress']) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'y').exists()


def test_an_unknown_variant_is_a_clear_error(tmp_path, capsys):
    assert main(['ablation', '--out', str(tmp_path / 'y'), '--variants', 'triple',
                 '--no-progress']) == 1
    assert "unknown variant(s) ['triple']" in capsys.readouterr().err
    assert not (tmp_path / 'y/bags').exists()


def test_an_unknown_schedule_phase_is_refused_before_the_demos(tmp_path):
    from remem_vla_ros.experiments import ablation
    with pytest.raises(ValueError, match="schedule_phase must be one of"):
        ablation.run(tmp_path / 'y', ['visual'], ['dual'], 1, 1, 1, 0, [], progress=False,
                     schedule_phase='drifting')
    assert not (tmp_path / 'y/bags').exists()


def test_ddim_steps_beyond_the_heads_timesteps_are_refused_before_training(tmp_path, capsys):
    assert main(['ablation', '--out', str(tmp_path / 'y'), '--train-option',
                 'model.action_head.train_steps=10', '--train-option',
                 'model.action_head.sample_steps=5', '--ddim-steps', '11',
                 '--no-progress']) == 1
    assert '--ddim-steps must be in [1, 10] (the DDPM timesteps dual trains with), got 11' in \
        capsys.readouterr().err
    assert not (tmp_path / 'y/bags').exists()


def test_every_variant_is_a_valid_training_override():
    from remem_vla_ros.experiments.ablation import _variant_options, VARIANTS
    from remem_vla_ros.training.config import load_train_config
    for variant in VARIANTS:
        config = load_train_config(None, ['dataset=d', 'out=o', *_variant_options(variant)])
        model = config.policy_config()
        assert model != load_train_config(None, ['dataset=d', 'out=o']).policy_config() \
            or variant == 'dual', variant
    memory_state = load_train_config(None, ['dataset=d', 'out=o', *_variant_options(
        'dual-memory-state')]).policy_config()
    assert memory_state.connector.read_memory_state is True
    pop5 = load_train_config(None, ['dataset=d', 'out=o', *_variant_options(
        'dual-pop5')]).policy_config()
    assert pop5.image_head.enabled and pop5.image_head.loss_weight == 5.0


def test_the_pretrained_backbone_is_the_one_the_training_options_ask_for(tmp_path):
    dataset = write_dataset(tmp_path / 'ds', lengths=(6, 5), size=32)
    wide = ['model.backbone.width=32', 'model.memory.width=32']
    path = pretrain_backbone(tmp_path / 'x', dataset, 2, False, wide)
    assert json.loads((path / 'pretrain.json').read_text())['backbone']['width'] == 32
    written = (path / 'backbone.safetensors').stat().st_mtime_ns
    assert pretrain_backbone(tmp_path / 'x', dataset, 2, False, wide) == path    # reused
    # The same OUT asked for the preset's width is refused, not loaded into a misfit.
    with pytest.raises(ValueError, match='width: 32 there, 64 now'):
        pretrain_backbone(tmp_path / 'x', dataset, 2, False, [])
    assert (path / 'backbone.safetensors').stat().st_mtime_ns == written


def test_bad_pretrain_options_are_refused_before_the_demos(tmp_path, capsys):
    base = ['ablation', '--out', str(tmp_path / 'y'), '--no-progress']
    for options, rc, message in (
            (['--pretrain-option', 'carry_ramp'], 2, "'carry_ramp' is not KEY=VALUE"),
            (['--pretrain-option', 'lr_max=1'], 1, "unknown pretrain option(s) ['lr_max']"),
            (['--pretrain-option', 'steps=5'], 1, 'the steps are --backbone-steps'),
            (['--pretrain-option', 'carry_ramp=1'], 1, 'carry_ramp must be in [0, 1)'),
            (['--pretrain-option', 'opening_frames=40'], 1, 'give both or neither'),
            (['--backbone-steps', '0', '--pretrain-option', 'carry_ramp=0.5'], 1,
             'nothing is pretrained')):
        assert main(base + options) == rc
        assert message in capsys.readouterr().err
        assert not (tmp_path / 'y/bags').exists()


def test_a_named_backbone_with_backbone_steps_is_refused_before_the_demos(tmp_path, capsys):
    assert main(['ablation', '--out', str(tmp_path / 'y'), '--backbone-steps', '5',
                 '--train-option', 'model.backbone.pretrained=/somewhere', '--no-progress']) == 1
    assert 'drop one (--backbone-steps 0 trains on the named backbone)' in capsys.readouterr().err
    assert not (tmp_path / 'y/bags').exists()
