# Two commands do everything on a fresh machine: `make demo` and `make test` (both run `setup`).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# Open3D's wheel loads these at import time (libusb and the GL/X11 stack even without a screen).
SYSTEM_PACKAGES := libusb-1.0-0 libgl1 libegl1 libx11-6 libgomp1
# Headless rendering of grasp trials (MuJoCo on EGL or OSMesa) and the browser test of scene.html;
# without them those pictures fall back to matplotlib and that test skips with its reason.
OPTIONAL_PACKAGES := libegl-mesa0 libosmesa6 chromium

.PHONY: setup system-packages demo test test-fast clean studies pretrained

setup: system-packages $(VENV)/.installed

system-packages:
	@command -v dpkg-query >/dev/null || { echo "note: not a Debian system; make sure Open3D's libraries ($(SYSTEM_PACKAGES)) are installed"; exit 0; }; \
	absent() { for p in "$$@"; do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done; }; \
	missing=$$(absent $(SYSTEM_PACKAGES)); optional=$$(absent $(OPTIONAL_PACKAGES)); \
	if [ -n "$$missing$$optional" ] && [ "$$(id -u)" = 0 ]; then \
	  echo "installing system packages: $$missing $$optional"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing $$optional >/dev/null; \
	elif [ -n "$$missing" ]; then \
	  echo "error: Open3D needs these system packages, which are missing: $$missing" >&2; \
	  echo "       install them as root: apt-get install $$missing" >&2; exit 1; \
	elif [ -n "$$optional" ]; then \
	  echo "note: missing $$optional (headless rendering, browser test): install them as root to use them"; \
	fi

$(VENV)/.installed: pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev,sim]'
	@touch $@

# The demo ends with the whole chain on a generated scene, scan to grasp, with the net just trained.
DEMO_RUN := outputs/demo-pipeline

demo: setup
	$(PY) -m shapes.generate out=data/thesis
	$(PY) train.py data.dir=data/thesis train.epochs=8 hydra.run.dir=outputs/demo
	$(PY) -m shapes.scenes out=data/demo-scene seed=0
	$(PY) -m pipeline input=data/demo-scene/scene.pcd checkpoint=outputs/demo hydra.run.dir=$(DEMO_RUN)
	@echo "the demo scene in 3D (points, objects, fitted shapes, grasps): open" \
	  "file://$(abspath $(DEMO_RUN))/scene/scene.html in a browser"

# Two workers or more (pytest-xdist), each module's tests on one (they share its fixtures).
PYTEST := $(PY) -m pytest --numprocesses=auto --maxprocesses=4 --dist=loadscope

test: setup
	$(PY) -m ruff check .
	$(PYTEST)

# While working: everything but the tests marked slow (about 2 minutes on 2 cores).
test-fast: setup
	$(PY) -m ruff check .
	$(PYTEST) -m "not slow"

# The studies (docs/results.md): `make study-architectures` trains the sweep (started again, it
# runs only the jobs missing or unfinished), compares its runs on the synthetic test split, the
# corruption suite, open-set shapes and, where ../shared/real is, the real objects, and copies the
# comparison's tables and figures to docs/results/<study>/, keeping the rows there of runs whose
# folders this machine lacks. CPU hours: see docs/results.md.
STUDIES := architectures proportions dataset_size resolution views
REAL ?= ../shared/real/manifest.csv
STUDY_MEASURES := study.corruption_size=50 study.open_set_size=200 \
  $(if $(wildcard $(REAL)),real=$(REAL))

studies: $(addprefix study-,$(STUDIES))

study-%: setup
	$(PY) train.py -m study=$*
	$(PY) evaluate.py sweep=multirun/study/$* $(STUDY_MEASURES) hydra.run.dir=outputs/study/$* \
	  $(if $(wildcard docs/results/$*/comparison.csv),earlier=docs/results/$*/comparison.csv) \
	  $(if $(filter architectures,$*),'study.baselines=[geometric,default]')
	mkdir -p docs/results/$*
	cp outputs/study/$*/comparison.md outputs/study/$*/comparison.csv outputs/study/$*/*.png \
	  docs/results/$*/

# The shipped checkpoint, model/pretrained/default: an ensemble of four thesis nets and a gate
# trained with the negative class (README, "Training"), each trained unless exported already
# (about 6 hours on 2 cores in all), then assembled and scored (model.ensemble), replacing the
# folder whole.
MEMBERS := robust_s0 full_s1 clean48000_s1 full_s2
GATE := gate16_s4
MEMBER_robust_s0 := experiment=pretrained
MEMBER_full_s1 := experiment=pretrained randomize=full seed=1
MEMBER_clean48000_s1 := seed=1 splits.train=48000
MEMBER_full_s2 := experiment=pretrained randomize=full seed=2
MEMBER_gate16_s4 := experiment=pretrained randomize=full proportions=open_set seed=4

outputs/pretrained/%/metrics.json: | setup
	$(PY) train.py $(MEMBER_$*) train.export=outputs/pretrained/$*

pretrained: $(MEMBERS:%=outputs/pretrained/%/metrics.json) outputs/pretrained/$(GATE)/metrics.json
	$(PY) -m model.ensemble model/pretrained/default $(MEMBERS:%=outputs/pretrained/%) \
	  --gate outputs/pretrained/$(GATE) --replace

clean:
	rm -rf $(VENV) outputs multirun data .pytest_cache .ruff_cache
