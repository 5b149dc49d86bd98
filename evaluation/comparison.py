"""Comparing the runs of a training sweep: one row per run, grouped figures, confusion tables.

A sweep folder is what `python train.py -m ...` writes: one sub-folder per job with its
`.hydra/overrides.yaml`, and, when the job finished, `metrics.json` and `checkpoints/best`. A job
that failed or left no checkpoint is a row with its status, never dropped. `compare` (what
`python evaluate.py sweep=DIR` does) writes the comparison's tables, figures and report; given
an earlier comparison.csv of the same study, it keeps that one's rows for the runs the sweep
folder no longer holds (a study whose run folders stayed on another machine).
"""

import csv
import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml
from jax.tree_util import tree_leaves as jax_leaves

from evaluation import open_set, report, robustness
from evaluation.harness import SceneCache, check_settings, classify_objects, config_paths, progress
from evaluation.labels import OTHER, read_manifest
from evaluation.metrics import per_class, summary
from model.inference import Classifier, recipe_split
from model.openset import check_score
from pipeline.geometric import GEOMETRIC
from pipeline.scene import PipelineSpec
from shapes import CLASSES, InputError
from shapes.atomic import write_json
from shapes.settings import build

METRICS = ("val_accuracy", "test_accuracy", "time_to_target_s", "train_samples_per_s", "wall_s")


def sweep_runs(folder) -> list[dict]:
    """One row per job folder: run, status, the overrides that vary across the sweep (the
    `overrides` text and one column per key), and the run's metrics."""
    folder = Path(folder)
    # A job's folder is Hydra's subdir: a number, or (a study's) its overrides, which may hold /.
    jobs = sorted((p.parent.parent for p in folder.rglob(".hydra/overrides.yaml")),
                  key=lambda p: (len(str(p)), str(p))) if folder.is_dir() else []
    if not jobs:
        raise InputError(f"sweep={folder}: no job folders (with .hydra/overrides.yaml) in it")
    overrides = {job: _overrides(job) for job in jobs}
    varying = sorted({k for o in overrides.values() for k in o
                      if len({str(v.get(k)) for v in overrides.values()}) > 1})
    rows = []
    for job in jobs:
        row = {"run": str(job.relative_to(folder)),
               "overrides": " ".join(f"{k}={overrides[job].get(k, '')}" for k in varying)}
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
            row |= recalls(metrics.get("confusion"), metrics.get("classes", CLASSES))
        rows.append(row)
    return rows


def earlier_rows(path) -> tuple[list[dict], list[str]]:
    """The rows of an earlier comparison.csv as compare made them (numbers as numbers, an empty
    cell as None, no confusion matrix) and its swept keys: the columns between status and
    val_accuracy, kept as text."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"earlier={path}: no such file")
    try:
        with path.open(newline="") as stream:
            reader = csv.DictReader(stream)
            columns, rows = reader.fieldnames or [], list(reader)
    except (UnicodeDecodeError, csv.Error) as error:
        raise InputError(f"earlier={path}: not a CSV file ({error})") from None
    if columns[:2] != ["run", "status"] or "val_accuracy" not in columns:
        raise InputError(f"earlier={path}: not a comparison.csv (its columns are not run, "
                         f"status, the swept keys, val_accuracy, ...)")
    keys = columns[2:columns.index("val_accuracy")]
    out = []
    for row in rows:
        try:
            numbers = {c: None if row[c] in ("", None) else float(row[c])
                       for c in columns[columns.index("val_accuracy"):]}
        except ValueError as error:
            raise InputError(f"earlier={path}: run {row['run']}: {error}") from None
        if numbers.get("parameters") is not None:
            numbers["parameters"] = int(numbers["parameters"])
        out.append({"run": row["run"], "status": row["status"], **{k: row[k] for k in keys},
                    "overrides": " ".join(f"{k}={row[k]}" for k in keys), **numbers})
    return out, keys


def merged(earlier: list[dict], rows: list[dict]) -> list[dict]:
    """The earlier rows in their order, each replaced by this comparison's row of the same run
    where it has one, then this comparison's other rows."""
    current = {row["run"]: row for row in rows}
    kept = [current.pop(row["run"], row) for row in earlier]
    return kept + list(current.values())


def recalls(confusion, classes) -> dict:
    """recall_<class> of each of the four classes from a confusion matrix (None for a class with
    no shape)."""
    if confusion is None or not len(confusion):
        return {}
    figures = per_class(np.asarray(confusion), classes)
    return {f"recall_{name}": None if np.isnan(figures[name]["recall"])
            else figures[name]["recall"] for name in CLASSES if name in figures}


def varying_keys(rows: list[dict]) -> list[str]:
    """The override keys that differ between runs (the sweep's axes), seed last."""
    return seed_last(k for k in rows[0] if k not in ("run", "overrides", "status", "confusion",
                                                     *METRICS) and not k.startswith("recall_"))


def seed_last(keys) -> list[str]:
    return sorted(set(keys), key=lambda k: (k == "seed", k))


def grouped(rows: list[dict], key: str, metric: str = "test_accuracy") -> list[tuple]:
    """(value, mean, std, n) of `metric` over the finished runs for each value of `key`; the
    spread is over everything else (the seeds, the other axes)."""
    out = []
    for value in dict.fromkeys(r[key] for r in rows):
        values = [r[metric] for r in rows if r[key] == value and r.get(metric) is not None]
        if values:
            out.append((value, float(np.mean(values)), float(np.std(values)), len(values)))
    return out


CURVE_METRICS = ("test_accuracy", "real_accuracy", "corruption_accuracy")


def curves(rows: list[dict], key: str) -> dict[str, list[tuple]] | None:
    """For a key whose values are all numbers (a dataset's size, a grid's side): each of
    CURVE_METRICS that some run has, as its `grouped` (value, mean, std, n) in the order of the
    values, the values as numbers; None for a key with a value that is not a number."""
    try:
        order = sorted({float(r[key]) for r in rows})
    except (TypeError, ValueError):
        return None
    out = {}
    for metric in CURVE_METRICS:
        groups = {float(g[0]): g[1:] for g in grouped(rows, key, metric)}
        if groups:
            out[metric] = [(x, *groups[x]) for x in order if x in groups]
    return out


def plot_grouped(path, rows: list[dict], key: str) -> None:
    """A numeric key's learning curve (`curves`, log x where its values span 8x or more), or
    test accuracy by value as bars; means and the spread over the other runs."""
    from model.figures import pyplot, save_figure

    plt = pyplot()
    lines = curves(rows, key)
    if lines:
        figure, ax = plt.subplots(figsize=(6.5, 3.8))
        for metric, groups in lines.items():
            x, mean, std, _ = zip(*groups, strict=True)
            ax.errorbar(x, mean, yerr=std, marker="o", capsize=3,
                        label=metric.removesuffix("_accuracy"))
        values = [g[0] for groups in lines.values() for g in groups]
        if max(values) >= 8 * min(values) > 0:
            ax.set_xscale("log")
        ax.set_xticks(sorted(set(values)), [f"{v:g}" for v in sorted(set(values))])
        ax.minorticks_off()
        ax.legend()
        ax.grid(alpha=0.3)
        ax.set(ylabel="accuracy", xlabel=key, title=f"accuracy by {key} (mean, std)")
        save_figure(figure, path)
        return
    groups = grouped(rows, key)
    figure, ax = plt.subplots(figsize=(1.2 * len(groups) + 2, 3.5))
    ax.bar(range(len(groups)), [g[1] for g in groups], yerr=[g[2] for g in groups], capsize=4,
           color="tab:blue")
    ax.set_xticks(range(len(groups)), [f"{g[0]}\n(n={g[3]})" for g in groups])
    low = min(g[1] - g[2] for g in groups) if groups else 0
    ax.set(ylabel="test accuracy", xlabel=key, ylim=(max(0, low - 0.05), 1.0),
           title=f"test accuracy by {key} (mean, std)")
    save_figure(figure, path)


def _overrides(job: Path) -> dict:
    """The job's overrides as {key: value}, without +/~ prefixes."""
    items = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text()) or []
    out = {}
    for item in items:
        key, _, value = str(item).partition("=")
        out[key.lstrip("+~")] = value
    return out


def with_keys(row: dict, overrides: dict, keys: list[str]) -> dict:
    """The row with the `keys` it lacks taken from its job's `overrides` (a key this sweep does
    not vary is still one of them) and its `overrides` text naming every key it has."""
    row = row | {k: v for k, v in overrides.items() if k in keys and k not in row}
    return row | {"overrides": " ".join(f"{k}={row[k]}" for k in keys if k in row)}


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
    """A sweep's runs side by side, each finished one also measured as `config.study` asks (real
    objects with real=, the corruption suite, open-set AUROC), the baselines that do not train
    beside them; writes comparison.csv/.md, a summary per swept key, figures and report.md."""
    check_settings(config)
    rows = sweep_runs(config.sweep)
    keys = varying_keys(rows)
    earlier, earlier_keys = earlier_rows(config.earlier) if config.get("earlier") else ([], [])
    if earlier_keys:
        keys = seed_last([*keys, *earlier_keys])
        rows = [with_keys(row, _overrides(Path(config.sweep) / row["run"]), keys)
                for row in rows]
    study = StudySpec.from_config(config.get("study") or {})
    manifests = config_paths(config.real)
    objects = [o for m in manifests for o in read_manifest(m).objects]
    cache = SceneCache(PipelineSpec.from_config(config))
    measured = Measurer(study, objects, cache, run / "measures")
    for row in rows:
        if row["status"] == "ok":
            row |= measured.run(row["run"], Path(config.sweep) / row["run"])
    finished = [Path(config.sweep) / r["run"] for r in rows if r["status"] == "ok"]
    for name in study.baselines:
        if not finished:
            raise InputError(f"study.baselines: no finished run whose recipe {name} could use")
        rows.append(measured.baseline(name, finished[0], keys))
    rows = merged(earlier, rows)
    measures = study.columns(bool(objects))
    columns = ["run", "status", *keys, "val_accuracy", "test_accuracy", "time_to_target_s",
               "train_samples_per_s", "wall_s", *measures,
               *(f"recall_{c}" for c in CLASSES),
               *((f"real_recall_{c}" for c in CLASSES) if objects else ())]
    report.write_csv(run / "comparison.csv", rows, columns)
    shown = columns[:columns.index("wall_s") + 1 + len(measures)]
    table = report.markdown_table(shown, [[r.get(c, "") for c in shown] for r in rows])
    summaries = [summary_table(rows, key, measures, bool(objects))
                 for key in keys if key != "seed"]
    report.write_text(run / "comparison.md", "\n".join([*summaries, table]))
    lines = [f"# Sweep {config.sweep}\n", f"{len(rows)} runs, "
             f"{sum(r['status'] == 'ok' for r in rows)} finished.\n", *summaries, table]
    for key in (k for k in keys if k != "seed"):
        if grouped(rows, key):
            plot_grouped(run / f"by_{key}.png", rows, key)
            lines.append(f"![accuracy by {key}](by_{key}.png)\n")
    for row in rows:
        if row.get("confusion"):
            lines += [f"## Run {row['run']}: {row['overrides']}\n",
                      report.confusion_markdown(row["confusion"])]
    report.write_text(run / "report.md", "\n".join(lines))
    return rows


SUMMARY_METRICS = ("test_accuracy", "time_to_target_s", "train_samples_per_s")


def summary_table(rows: list[dict], key: str, measures: list[str], real: bool) -> str:
    """Markdown: per value of `key`, the runs' count and each metric's mean +- std over them
    (the seeds), then the recall of each class on the test split (and the real objects)."""
    metrics = [*SUMMARY_METRICS[:1], *measures, *SUMMARY_METRICS[1:]]
    recalls = [f"recall_{c}" for c in CLASSES] + ([f"real_recall_{c}" for c in CLASSES]
                                                 if real else [])
    values = list(dict.fromkeys(r[key] for r in rows if r.get("test_accuracy") is not None))
    body = []
    for value in values:
        group = [r for r in rows if r[key] == value and r.get("test_accuracy") is not None]
        body.append([value, len(group), *(mean_std([r.get(m) for r in group], m)
                                          for m in [*metrics, *recalls])])
    return f"### By {key} (mean +- std over runs)\n\n" + report.markdown_table(
        [key, "n", *metrics, *recalls], body)


def mean_std(values: list, metric: str) -> str:
    """'m +- s' of the values that are numbers ('m' for one, '' for none); accuracies in %."""
    numbers = [float(v) for v in values if isinstance(v, int | float) and np.isfinite(v)]
    if not numbers:
        return ""
    scale, digits = ((100, 1) if "accuracy" in metric or "recall" in metric
                     else (1, 3) if "auroc" in metric else (1, 0))
    mean, std = scale * np.mean(numbers), scale * np.std(numbers)
    if metric == "parameters":
        return f"{mean:,.0f}"
    return f"{mean:.{digits}f}" + (f" +- {std:.{digits}f}" if len(numbers) > 1 else "")


@dataclass(frozen=True)
class StudySpec:
    """What each finished run of a study is measured on besides its own test split (0: not)."""

    corruption_size: int = 0   # test shapes of the recipe under the corruption suite
    corruption_families: tuple | None = None  # the suite's families to run (None: all)
    open_set_size: int = 0     # validation and test shapes for the open-set AUROC
    open_set_per_family: int = 30
    open_set_score: str = "mahalanobis"
    symmetric: bool = False    # the runs' nets averaged over their symmetries (model.symmetry)
    # Classifiers the sweep does not train, rows beside its runs: geometric, default (the
    # shipped checkpoint) or a run folder.
    baselines: tuple = ()

    def __post_init__(self):
        for name in ("corruption_size", "open_set_size", "open_set_per_family"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0 or value == 1:
                raise InputError(f"{name}={value!r} must be 0 or an integer >= 2")
        try:
            check_score(self.open_set_score)
        except InputError as error:
            raise InputError(f"open_set_score={self.open_set_score!r} is not a score "
                             f"({error})") from None
        if not isinstance(self.symmetric, bool):
            raise InputError(f"symmetric={self.symmetric!r} must be true or false")
        if self.corruption_families is not None:
            robustness.chosen_families(self.corruption_families, "corruption_families")
        for name in self.baselines:
            if not isinstance(name, str) or not name:
                raise InputError(f"baselines: {name!r} is not a classifier's name")

    @classmethod
    def from_config(cls, config) -> "StudySpec":
        return build(cls, config, "study")

    def columns(self, real: bool) -> list[str]:
        return [*(["real_accuracy"] if real else []),
                *(["corruption_accuracy"] if self.corruption_size else []),
                *(["open_set_auroc"] if self.open_set_size else []), "parameters"]


class Measurer:
    """Measures classifiers as a StudySpec asks, each result kept in `folder` under the row's
    name with a key of what it was made from, so that a comparison started again measures only
    what is new."""

    def __init__(self, study: StudySpec, objects: list, cache: SceneCache, folder: Path):
        self.study, self.objects, self.cache, self.folder = study, objects, cache, folder

    def run(self, name: str, folder: Path) -> dict:
        """The measures of a finished run's best checkpoint."""
        def measures():
            return self.measure(Classifier(folder, rejector=None, symmetric=self.study.symmetric),
                                folder)

        return self._kept(name, (folder / "metrics.json").read_text(), measures)

    def baseline(self, name: str, recipe_run: Path, keys: list[str]) -> dict:
        """A row for the baseline `name` on the recipe of a finished run: accuracy and per-class
        recall on as many shapes of its test split as the runs were tested on, and the measures
        (for geometric no open-set AUROC: a rejector scores a network's logits and features)."""
        from pipeline.classify import load_classifier

        classifier = load_classifier(name, rejector=None, symmetric=self.study.symmetric)
        if tuple(classifier.record["classes"]) != CLASSES:
            raise InputError(f"study.baselines: {name} tells {classifier.record['classes']}, "
                             f"not the four classes")
        checkpoint = None if name == GEOMETRIC else name
        classifier.record = classifier.record | {
            "dataset": Classifier(recipe_run, rejector=None).record["dataset"]}
        size = int(np.sum(json.loads((recipe_run / "metrics.json").read_text())["confusion"]))

        def figures():
            split = recipe_split(classifier.record, "test", size)
            probabilities = classifier.grids(split.voxels)
            test = summary([CLASSES[i] for i in split.labels],
                           [CLASSES[i] for i in probabilities.argmax(axis=1)], probabilities)
            return {"test_accuracy": test["accuracy"], "confusion": test["confusion"],
                    **recalls(test["confusion"], CLASSES), **self.measure(classifier, checkpoint)}

        return {"run": name, "status": "ok", "overrides": f"baseline={name} (no training)",
                **{k: name if k != "seed" else "" for k in keys},
                **self._kept(name, json.dumps(classifier.record, sort_keys=True, default=str),
                             figures)}

    def measure(self, classifier, checkpoint) -> dict:
        study, out = self.study, {"parameters": parameter_count(classifier)}
        if self.objects:
            found, _ = classify_objects(self.objects, classifier, self.cache, progress("object"))
            four = [r for r in found if r["true"] != OTHER]
            out["real_accuracy"] = float(np.mean([r["pred"] == r["true"] for r in four]))
            # Not from a confusion matrix: an object sent to recovery (`unknown`) is a miss.
            for name in CLASSES:
                some = [r["pred"] == name for r in four if r["true"] == name]
                out[f"real_recall_{name}"] = float(np.mean(some)) if some else None
        if study.corruption_size:
            try:
                out["corruption_accuracy"] = robustness.score(
                    classifier, study.corruption_size, 0, study.corruption_families
                )["mean_corruption_accuracy"]
            except InputError:  # a recipe of merged views has no corruption suite
                out["corruption_accuracy"] = None
        if study.open_set_size and checkpoint is not None:
            figures = open_set.measure(classifier, checkpoint, [study.open_set_score], 0.05,
                                       study.open_set_size, study.open_set_per_family, None, 0,
                                       None)[study.open_set_score]
            out["open_set_auroc"] = float(np.mean([f["auroc"]
                                                   for f in figures["families"].values()]))
        return out

    def _kept(self, name: str, source: str, compute) -> dict:
        """compute(), or what it gave before from the same `source` (what the measures are of:
        a run's metrics, a baseline's recipe) and settings."""
        settings = asdict(self.study) | {"baselines": None}  # which rows, not how measured
        if self.study.corruption_size:  # the suite's families as they are now, not as named
            settings["corruption_families"] = [family.name for family in robustness.chosen_families(
                self.study.corruption_families)]
        key = hashlib.sha256(json.dumps([source, settings,
                                         [str(o.cloud) for o in self.objects]]).encode()
                             ).hexdigest()
        kept = self.folder / (name.replace("/", "_") + ".json")
        if kept.is_file():
            saved = json.loads(kept.read_text())
            if saved.get("key") == key:
                return saved["measures"]
        measures = compute()
        kept.parent.mkdir(parents=True, exist_ok=True)
        write_json(kept, {"key": key, "measures": measures})
        return measures


def parameter_count(classifier) -> int | None:
    """The trained parameters of a classifier's models (None for one without a model)."""
    models = getattr(classifier, "models", None)
    if models is None:
        return None
    from flax import nnx

    return int(sum(np.size(leaf) for model in models
                   for leaf in jax_leaves(nnx.state(model, nnx.Param))))
