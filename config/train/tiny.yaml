# Training preset: the tiny model on CPU (tests, the simulated memory benchmark, the demo).
# remem-vla train --config config/train/tiny.yaml dataset=DIR out=DIR [key=value ...]
model_preset: tiny
model: {}                 # dotted overrides of the model preset, e.g. memory.levels: frame
steps: 2000
batch_size: 8             # slots (episodes walked in parallel), in total across ranks
lr: 3.0e-4                # higher than the paper's 5e-5: the tiny model trains from scratch
lr_min: 1.0e-6
warmup_steps: 50
weight_decay: 0.01
grad_clip: 1.0
keyframe_weight: 1.0       # action-loss weight of departure keyframes (1: uniform, the paper)
stagger_slots: true        # slot i first walks i/B of an episode, so slot phases spread (README)
replay_frames: 0           # >0: the loss draws frames from a ring of the last N walked (README)
image_noise: 0.0           # std, grey levels, of pixel noise on the input frames (README)
seed: 0
device: auto
prefetch_workers: 2
prefetch_frames: 4
log_every: 10
checkpoint_every: 500
val_episodes: 0
val_every: 500
val_max_frames: 100
tensorboard: false
