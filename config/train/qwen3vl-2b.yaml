# Training preset: the paper's recipe (section 4.1) for Qwen3-VL-2B on GPUs.
# torchrun --nproc_per_node=8 -m remem_vla_ros.cli.train --config config/train/qwen3vl-2b.yaml \
#   dataset=DIR out=DIR
model_preset: qwen3vl-2b  # frozen Qwen/Qwen3-VL-2B-Instruct; model.backbone.pretrained=PATH
model: {}
steps: 150000
batch_size: 64            # total: 8 GPUs x 8 slots
lr: 5.0e-5                # AdamW, cosine 5e-5 -> 1e-7
lr_min: 1.0e-7
warmup_steps: 1000
weight_decay: 0.01
grad_clip: 1.0
keyframe_weight: 1.0       # action-loss weight of departure keyframes (1: uniform, the paper)
stagger_slots: true        # slot i first walks i/B of an episode, so slot phases spread (README)
replay_frames: 0           # >0: the loss draws frames from a ring of the last N walked (README)
seed: 0
device: auto
prefetch_workers: 4
prefetch_frames: 8
log_every: 50
checkpoint_every: 5000
val_episodes: 8
val_every: 5000
val_max_frames: 300
tensorboard: false
