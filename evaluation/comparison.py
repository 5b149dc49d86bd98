"""Comparing the runs of a training sweep: one row per run, grouped figures, confusion tables.

A sweep folder is what `python train.py -m ...` writes: one sub-folder per job with its
`.hydra/overrides.yaml`, and, when the job finished, `metrics.json` and `checkpoints/best`. A job
that failed or left no checkpoint is a row with its status, never dropped. `compare` (what
`python evaluate.py sweep=DIR` does) writes the comparison's tables, figures and report.
"""

from pathlib import Path

import numpy as np
import yaml

from evaluation import report
from evaluation.harness import SceneCache, classify_objects, config_paths, progress
from evaluation.labels import OTHER, read_manifest
from model.inference import Classifier
from pipeline.scene import PipelineSpec
from shapes import InputError

METRICS = ("val_accuracy", "test_accuracy", "time_to_target_s", "train_samples_per_s", "wall_s")


def sweep_runs(folder) -> list[dict]:
    """One row per job folder: run, status, the overrides that vary across the sweep (the
    `overrides` text and one column per key), and the run's metrics."""
    import json

    folder = Path(folder)
    jobs = sorted((p for p in folder.iterdir() if (p / ".hydra" / "overrides.yaml").is_file()),
                  key=lambda p: (len(p.name), p.name)) if folder.is_dir() else []
    if not jobs:
        raise InputError(f"sweep={folder}: no job folders (with .hydra/overrides.yaml) in it")
    overrides = {job: _overrides(job) for job in jobs}
    varying = sorted({k for o in overrides.values() for k in o
                      if len({str(v.get(k)) for v in overrides.values()}) > 1})
    rows = []
    for job in jobs:
        row = {"run": job.name, "overrides": " ".join(f"{k}={overrides[job].get(k, '')}"
                                                        for k in varying)}
        row |= {k: overrides[job].get(k, "") for k in varying}
        metrics_file = job / "metrics.json"
        if not metrics_file.is_file():
            row["status"] = "failed: no metrics.json" + _last_error(job)
        elif not (job / "checkpoints" / "best").is_dir():
            row["status"] = "no checkpoint"
        else:
            row["status"] = "ok"
        if metrics_file.is_file():
            metrics = json.loads(metrics_file.read_text())
            row |= {k: metrics.get(k) for k in METRICS}
            row["confusion"] = metrics.get("confusion")
        rows.append(row)
    return rows


def varying_keys(rows: list[dict]) -> list[str]:
    """The override keys that differ between runs (the sweep's axes), seed last."""
    keys = [k for k in rows[0] if k not in ("run", "overrides", "status", "confusion", *METRICS,
                                            "real_accuracy")]
    return sorted(keys, key=lambda k: (k == "seed", k))


def grouped(rows: list[dict], key: str, metric: str = "test_accuracy") -> list[tuple]:
    """(value, mean, std, n) of `metric` over the finished runs for each value of `key`; the
    spread is over everything else (the seeds, the other axes)."""
    out = []
    for value in dict.fromkeys(r[key] for r in rows):
        values = [r[metric] for r in rows if r[key] == value and r.get(metric) is not None]
        if values:
            out.append((value, float(np.mean(values)), float(np.std(values)), len(values)))
    return out


def plot_grouped(path, rows: list[dict], key: str, metric: str = "test_accuracy") -> None:
    from model.figures import pyplot, save_figure

    plt = pyplot()
    groups = grouped(rows, key, metric)
    figure, ax = plt.subplots(figsize=(1.2 * len(groups) + 2, 3.5))
    ax.bar(range(len(groups)), [g[1] for g in groups], yerr=[g[2] for g in groups], capsize=4,
           color="tab:blue")
    ax.set_xticks(range(len(groups)), [f"{g[0]}\n(n={g[3]})" for g in groups])
    low = min(g[1] - g[2] for g in groups) if groups else 0
    ax.set(ylabel=metric.replace("_", " "), xlabel=key, ylim=(max(0, low - 0.05), 1.0),
           title=f"{metric.replace('_', ' ')} by {key} (mean, std)")
    save_figure(figure, path)


def _overrides(job: Path) -> dict:
    """The job's overrides as {key: value}, without +/~ prefixes."""
    items = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text()) or []
    out = {}
    for item in items:
        key, _, value = str(item).partition("=")
        out[key.lstrip("+~")] = value
    return out


def _last_error(job: Path) -> str:
    """': <the last line of the job's log that names an error>', or ''."""
    for name in ("train.log", f"{job.name}.log"):
        log = job / name
        if log.is_file():
            lines = [line.strip() for line in log.read_text(errors="replace").splitlines()
                     if "error" in line.lower()]
            if lines:
                return f": {lines[-1][:200]}"
    return ""


def compare(config, run: Path) -> list[dict]:
    """A sweep's runs side by side; with real=, each finished run's accuracy on the real
    objects (oracle segmentation)."""
    rows = sweep_runs(config.sweep)
    spec = PipelineSpec.from_config(config)
    manifests = config_paths(config.real)
    objects = [o for m in manifests for o in read_manifest(m).objects]
    cache = SceneCache(spec, config.camera_pitch_deg)
    for row in rows:
        if objects and row["status"] == "ok":
            classifier = Classifier(Path(config.sweep) / row["run"])
            found, _ = classify_objects(objects, classifier, cache, progress("object"))
            four = [r for r in found if r["true"] != OTHER]
            row["real_accuracy"] = float(np.mean([r["pred"] == r["true"] for r in four]))
    keys = varying_keys(rows)
    columns = ["run", "status", *keys, "val_accuracy", "test_accuracy", "time_to_target_s",
               "train_samples_per_s", "wall_s", *(["real_accuracy"] if objects else [])]
    report.write_csv(run / "comparison.csv", rows, columns)
    table = report.markdown_table(columns, [[r.get(c, "") for c in columns] for r in rows])
    report.write_text(run / "comparison.md", table)
    lines = [f"# Sweep {config.sweep}\n", f"{len(rows)} runs, "
             f"{sum(r['status'] == 'ok' for r in rows)} finished.\n", table]
    for key in (k for k in keys if k != "seed"):
        if grouped(rows, key):
            plot_grouped(run / f"by_{key}.png", rows, key)
            lines.append(f"![test accuracy by {key}](by_{key}.png)\n")
    for row in rows:
        if row.get("confusion"):
            lines += [f"## Run {row['run']}: {row['overrides']}\n",
                      report.confusion_markdown(row["confusion"])]
    report.write_text(run / "report.md", "\n".join(lines))
    return rows
