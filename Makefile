# remem_vla_ros developer entry points. `make demo` and `make test` are the two a user needs;
# each bootstraps .venv on first use (about 1-2 minutes) and is a no-op install after that.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

# Every process started from here keeps DDS discovery on loopback, in a domain of its own:
# without this, discovery multicasts on the machine's network interface.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID := $(shell $(PYTHON) -c 'import os, random; print(random.Random(os.getpid()).randint(1, 100))')
export PYTHONUNBUFFERED := 1

# The training recipe both ablations below use (BENCHMARKS.md, from the twentieth attempt on).
ABLATION_RECIPE := \
	--train-option model.action_head.prediction=sample --train-option model.use_state=true \
	--train-option model.action_frame=relative --train-option model.action_head.noise_samples=4 \
	--train-option start_slots=4 --train-option start_frames=10 --train-option keyframe_weight=10 \
	--train-option replay_frames=1536

# The memory ablation as last run for BENCHMARKS.md ("twentieth" and "twenty-first attempt": the
# spatial task, the committed checkpoint's recipe and frozen backbone, the memory levels against
# each other, POP off and b = 0.3; about 40-55 min a variant on 2 CPU cores). The checkpoint's
# recipe and how its backbone was pretrained: checkpoints/tiny-memory-dual/RECIPE.md.
ABLATION_ARGS ?= --tasks spatial --variants dual none chunk frame dual-no-pop dual-b0.3 \
	--demos 40 --steps 16000 \
	--eval-episodes 60 --ros-episodes 0 --execute-ticks 15 --ddim-steps 5 --perturb-rate 0.3 \
	--image-format png --backbone-steps 0 \
	--train-option model.backbone.pretrained=checkpoints/tiny-memory-dual \
	$(ABLATION_RECIPE)

# What the single-task ablations below share: 100 balanced PNG demos with perturbations,
# 16,000 steps, 60 fast-mode evaluation episodes with chunks followed 15 ticks, 5 DDIM steps.
ABLATION_ONE_TASK := --demos 100 --balanced --steps 16000 --eval-episodes 60 --ros-episodes 0 \
	--execute-ticks 15 --ddim-steps 5 --perturb-rate 0.3 --image-format png

# The visual-memory ablation as last run ("twenty-sixth attempt": the block order fixed, the
# 128-wide frozen backbone that checkpoints/tiny-memory-visual holds, the memory levels against
# each other; two variants side by side, about 80 min a pair on 2 CPU cores).
ABLATION_VISUAL_ARGS ?= --tasks visual --task-option visual:order=red,green,yellow \
	--variants dual none frame chunk --jobs 2 $(ABLATION_ONE_TASK) --backbone-steps 0 \
	--train-option model.backbone.pretrained=checkpoints/tiny-memory-visual \
	--train-option model.backbone.width=128 --train-option model.memory.width=128 \
	$(ABLATION_RECIPE)

# The sequential-memory ablation from nothing ("thirty-fifth attempt": press three buttons in the
# instructed order; its own 128-wide backbone, pretrained by the ablation with the text
# objective; two variants side by side, about 3.5 hours on 2 CPU cores). The rows in
# BENCHMARKS.md were run stage by stage on the dataset and backbone this command writes.
ABLATION_SEQUENTIAL_ARGS ?= --tasks sequential --variants dual none frame chunk --jobs 2 \
	$(ABLATION_ONE_TASK) --backbone-steps 3000 \
	--train-option model.backbone.width=128 --train-option model.memory.width=128 \
	$(ABLATION_RECIPE)

# Sequential with a 4 s rest at READY before each press ("thirty-sixth attempt"), longer than a
# chunk interval (k = 30 ticks, 3 s): does long-term memory help where the frame level must hold
# the count through 40 still ticks? On the frozen backbone of tiny-memory-sequential (the same
# weights as the thirty-fifth attempt's), three variants side by side, about 2 hours on 2 CPU
# cores. BENCHMARKS.md's rows are from this command, run on /work/exp/s43/backbone-text (those
# weights). `make ablation-sequential-pause SEQUENTIAL_PAUSE_S=2` runs the 2 s rests (shorter
# than a chunk interval, so leaving READY needs no timing; "thirty-seventh attempt", from this
# target: dual 90 %, frame 0 %, chunk 33 %); each rest has its own runs/ folder.
# SEQUENTIAL_PAUSE_VARIANTS picks the rows; variants already in that folder are not retrained
# ("thirty-eighth attempt": "dual frame chunk none dual-b0.3 dual-b0.9" added none 0 %, b = 0.3
# 97 %, b = 0.9 77 %; "thirty-ninth": "... dual-b0.7 dual-ema-anchor dual-no-pop" added b = 0.7
# 75 %, ema_anchor 45 %, POP off 93 %; "forty-first": "dual-b0 dual-b1" added b = 0 0 %, b = 1
# 73 %, from nothing on a fresh machine, 2 h 13 min).
SEQUENTIAL_PAUSE_S ?= 4
SEQUENTIAL_PAUSE_VARIANTS ?= dual frame chunk
ABLATION_SEQUENTIAL_PAUSE_ARGS ?= --tasks sequential \
	--task-option sequential:pause_s=$(SEQUENTIAL_PAUSE_S) \
	--variants $(SEQUENTIAL_PAUSE_VARIANTS) --jobs 3 $(ABLATION_ONE_TASK) --backbone-steps 0 \
	--train-option model.backbone.pretrained=checkpoints/tiny-memory-sequential \
	--train-option model.backbone.width=128 --train-option model.memory.width=128 \
	$(ABLATION_RECIPE)

# The episodic-memory ablation from nothing ("forty-second attempt": push the block across the
# line exactly 2 or 3 times; the block's side shows only the parity of the pushes so far). Its
# own 128-wide backbone, pretrained by the ablation with the text objective (as sequential's);
# dual and none side by side, about 1 h 40 min on 2 cores. EPISODIC_VARIANTS picks the rows;
# variants already in runs/ablation-episodic are not retrained. Each evaluation episode's chunk
# schedule starts at a phase drawn from its seed: locked to the episode's start, where the
# re-plans fell told a policy without memory its first push from its third (forty-third).
EPISODIC_VARIANTS ?= dual none
ABLATION_EPISODIC_ARGS ?= --tasks episodic --variants $(EPISODIC_VARIANTS) --jobs 2 \
	$(ABLATION_ONE_TASK) --backbone-steps 3000 --schedule-phase random \
	--train-option model.backbone.width=128 --train-option model.memory.width=128 \
	$(ABLATION_RECIPE)

# The spatial-memory ablation on the recipe that won sequential and episodic ("forty-fourth
# attempt"): its own 128-wide backbone pretrained by the ablation with the fade-in and the text
# objective, 100 balanced demos, each evaluation episode's chunk schedule at a drawn phase. The
# rows of ABLATION_ARGS above are the older recipe (the 64-wide `pt1`, 40 demos, locked phase).
# SPATIAL_VARIANTS picks the rows; variants already in the run's directory are not retrained.
# SPATIAL_STEPS: 24,000 trained checkpoints/tiny-memory-spatial (93 % with the phase drawn;
# "forty-fifth attempt"); the forty-fourth attempt's rows are SPATIAL_STEPS=16000 (dual 63 %).
# (The later --steps overrides ABLATION_ONE_TASK's.)
SPATIAL_VARIANTS ?= dual none
SPATIAL_STEPS ?= 24000
ABLATION_OWN_BACKBONE := --backbone-steps 3000 --schedule-phase random \
	--train-option model.backbone.width=128 --train-option model.memory.width=128 \
	$(ABLATION_RECIPE)
ABLATION_SPATIAL_ARGS ?= --tasks spatial --variants $(SPATIAL_VARIANTS) --jobs 2 \
	$(ABLATION_ONE_TASK) --steps $(SPATIAL_STEPS) $(ABLATION_OWN_BACKBONE)

# Spatial's 24,000-step recipe on the visual task with the block order drawn per episode (the
# lookup no earlier backbone learnt, twenty-second to twenty-ninth attempts) and on long_horizon
# with the order fixed ("forty-sixth attempt": dual 27 % and 0 %; with the go light, the
# forty-seventh: dual 0 %, chunk alone 2 %): each its own backbone and 100 balanced demos; from
# nothing about 2 h 10 min each, two runs side by side on 2 CPU cores. *_VARIANTS pick the rows
# ("dual chunk": two side by side); variants already in the run's directory are not retrained,
# and the table keeps their rows. long_horizon's start slots walk 40 frames, not 10: its
# episodes all move to READY for 2 s and part ways at frame 22, so 10 never showed the first
# pick's decision (forty-eighth attempt: 36 of 60 picked up at 24,000 steps, from 20; still
# 0 %). Its directory is new since then (runs/ablation-long-go-24000 holds the 10-frame rows).
VISUAL_DRAWN_VARIANTS ?= dual
ABLATION_VISUAL_DRAWN_ARGS ?= --tasks visual --variants $(VISUAL_DRAWN_VARIANTS) --jobs 2 \
	$(ABLATION_ONE_TASK) --steps 24000 $(ABLATION_OWN_BACKBONE)
LONG_HORIZON_VARIANTS ?= dual
ABLATION_LONG_HORIZON_ARGS ?= --tasks long_horizon \
	--task-option long_horizon:order=red,green,yellow --variants $(LONG_HORIZON_VARIANTS) \
	--jobs 2 $(ABLATION_ONE_TASK) --steps 24000 $(ABLATION_OWN_BACKBONE) \
	--train-option start_frames=40

.PHONY: venv demo arm-demo ablation ablation-visual ablation-sequential ablation-sequential-pause \
	ablation-episodic ablation-spatial ablation-visual-drawn ablation-long-horizon test bench \
	bench-model bench-bag2dataset bench-gpu docs clean

venv: $(STAMP)

# rclpy and the message packages come from PyPI here (the ros-pypi extra); see README.md for
# a ROS 2 Jazzy machine, where they come from apt instead.
$(STAMP): setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --use-pep517 -e '.[ros-pypi,test]'
	touch $@

# The closed-loop memory demo through the real ROS graph, with four committed checkpoints:
# spatial memory (tiny-memory-spatial, made by `make ablation-spatial`), visual memory
# (tiny-memory-visual, trained with the block order fixed; its RECIPE.md), sequential memory
# (tiny-memory-sequential) and sequential with 2 s rests, where it takes both memory levels
# (tiny-memory-sequential-pause2). tiny-memory-dual, the spatial one before, stays for
# `make ablation`, which trains on its frozen backbone.
demo: $(STAMP)
	$(VENV)/bin/remem-vla demo --out demo/spatial
	$(VENV)/bin/remem-vla demo --checkpoint checkpoints/tiny-memory-visual --tasks visual \
		--task-option visual:order=red,green,yellow --out demo/visual
	$(VENV)/bin/remem-vla demo --checkpoint checkpoints/tiny-memory-sequential \
		--tasks sequential --out demo/sequential
	$(VENV)/bin/remem-vla demo --checkpoint checkpoints/tiny-memory-sequential-pause2 \
		--tasks sequential --task-option sequential:pause_s=2 --out demo/sequential-pause2

# The mock arm alone, driven by a scripted trajectory stream.
arm-demo: $(STAMP)
	$(VENV)/bin/remem-vla arm-demo

# The memory ablation from nothing (see ABLATION_ARGS above).
ablation: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation $(ABLATION_ARGS)

ablation-visual: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation-visual $(ABLATION_VISUAL_ARGS)

ablation-sequential: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation-sequential $(ABLATION_SEQUENTIAL_ARGS)

ablation-sequential-pause: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation-sequential-pause$(SEQUENTIAL_PAUSE_S) \
		$(ABLATION_SEQUENTIAL_PAUSE_ARGS)

ablation-episodic: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation-episodic $(ABLATION_EPISODIC_ARGS)

ablation-spatial: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation-spatial-$(SPATIAL_STEPS) \
		$(ABLATION_SPATIAL_ARGS)

ablation-visual-drawn: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation-visual-drawn-24000 \
		$(ABLATION_VISUAL_DRAWN_ARGS)

ablation-long-horizon: $(STAMP)
	$(VENV)/bin/remem-vla ablation --out runs/ablation-long-start40 $(ABLATION_LONG_HORIZON_ARGS)

test: $(STAMP)
	$(PY) -m pytest test

bench: $(STAMP)
	$(VENV)/bin/remem-vla bench mock-arm

# Per-tick latency and training-step time of the tiny model on this CPU.
bench-model: $(STAMP)
	$(VENV)/bin/remem-vla bench model --preset tiny

# bag2dataset frames/s against the raw read+decode bound on the same synthetic bags, and RSS.
bench-bag2dataset: $(STAMP)
	$(VENV)/bin/remem-vla bench bag2dataset

# The paper-sized model (Qwen3-VL-2B shapes, random bf16 weights, no download) on a CUDA GPU.
bench-gpu: $(STAMP)
	$(VENV)/bin/remem-vla bench model --preset qwen3vl-2b --random-weights --device cuda \
	  --ticks 50 --train-batch 8 --train-steps 5

# Regenerate the parameter tables in README.md from the node schemas.
docs: $(STAMP)
	$(VENV)/bin/remem-vla docs --write README.md

clean:
	rm -rf $(VENV) build install log .pytest_cache
