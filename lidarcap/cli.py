"""The ``lidarcap`` command line: train, eval, predict, eval-real, stress, sweep, bench, compile, convert-lidarhuman26m."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from simlidar import __version__
from simlidar.atomic import write_text_atomic
from simlidar.cli import run_command
from simlidar.cli.fidelity import add_real_people_options, match_setup
from simlidar.errors import fail
from lidarcap import recipes, runtime
from lidarcap.curves import plot_runs, read_log
from lidarcap.metrics import format_table
from lidarcap.recipes import RECIPES, values


def _compile_ahead() -> None:
    """lidarcap's kernels numba's cache lacks for this CPU, compiled over the cores before a command
    needs them (``lidarcap/kernels.py``); under torchrun each rank compiles what it meets, as before
    (the ranks of a node would otherwise all compile the same list at once)."""
    # lazy: loads numba and the kernel list when the command runs
    from lidarcap import distributed
    from lidarcap.kernels import kernels
    from simlidar.kernels import compile_missing

    if distributed.context().world_size == 1:
        compile_missing(kernels=kernels())


def _train(args: argparse.Namespace) -> int:
    _compile_ahead()
    return _run_train(args)


def _run_train(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from lidarcap import distributed
    from lidarcap.model import ModelConfig
    from lidarcap.train import TrainOptions, train

    r = recipes.resolve(args.recipe, {k: getattr(args, k) for k in recipes.FIELDS})
    config = ModelConfig(variant=r.variant, smpl_joint_loss=not args.no_smpl_joint_loss, predict_trans=args.predict_trans,
                         body=args.body, width=r.width, dropout=r.dropout, joints=args.joints)  # fmt: skip
    opts = TrainOptions.from_recipe(args.recipe, r, device=args.device, workers=args.workers, resume=args.resume,
                                    init=args.init, seed=args.seed, max_windows=args.windows)  # fmt: skip
    say = distributed.context().main  # under torchrun, rank 0 alone speaks (and writes the run folder)
    if say and _no_tensorboard():
        print("lidarcap: tensorboard is not installed: logging to log.csv only", file=sys.stderr)
    if say:
        print(f"recipe {args.recipe}: " + ", ".join(f"{k} {v}" for k, v in r.to_dict().items()))
    last = train(args.data, args.out, config, opts, space_check=not args.no_space_check)
    if say:
        print(f"checkpoint: {last}")
    return 0


def _no_tensorboard() -> bool:
    """True when train cannot write TensorBoard events: the same import train's writer needs."""
    try:
        # lazy: probes the optional tensorboard (the import train's writer makes)
        import torch.utils.tensorboard  # noqa: F401
    except ImportError:
        return True
    return False


def _eval(args: argparse.Namespace) -> int:
    _compile_ahead()
    return _run_eval(args)


def _run_eval(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from simlidar.body import load_body
    from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
    from lidarcap.data import find_split
    from lidarcap.evaluate import evaluate_file

    state = load_checkpoint(args.ckpt)
    model = model_from_checkpoint(state, args.device)
    body = load_body(args.body or state["config"]["body"], device=args.device)
    path = find_split(args.data, args.split)
    results = evaluate_file(model, body, path, state.get("mean_rotmats"), args.batch_size, args.device)
    origin = state["source"] if "source" in state else f"epoch {state['epoch'] + 1}"  # official weights name their file
    print(f"{path} ({state['config']['variant']}, {origin})")
    print(format_table(results))
    if args.json:
        write_text_atomic(args.json, json.dumps({"data": str(path), "checkpoint": str(args.ckpt), **results}, indent=2) + "\n")
    return 0


def _predict(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
    from lidarcap.predict import is_simlidar_input, predict_file

    state = load_checkpoint(args.ckpt)
    model = model_from_checkpoint(state, args.device)
    if not is_simlidar_input(args.input):
        return _predict_real(args, state, model)
    out = predict_file(model, args.input, args.out, args.person, args.batch_size, args.device)
    print(f"wrote {out}")
    if args.view is not None:
        # lazy: rerun-sdk loads only for --view
        from lidarcap.view import write_prediction_view

        rrd = write_prediction_view(out, args.input, args.view or out.with_suffix(".rrd"), args.person,
                                  state["config"].get("body"), state["config"].get("joints", "regressed"))
        print(f"wrote {rrd} (prediction beside the ground truth); open it with: rerun {rrd}")
    return 0


def _predict_real(args: argparse.Namespace, state: dict, model) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from lidarcap.predict import predict_real

    out, frames, preds, skipped = predict_real(model, state["config"].get("body") or "open", state["config"].get("joints", "regressed"),
                                               args.input, args.out, args.boxes, args.topic, args.sensor, args.batch_size, args.device)  # fmt: skip
    for line in skipped:
        print(line)
    for k, p in enumerate(preds):
        first = p.track.crops[0]
        span = f"frame {first.frame_id}" if len(p.track.crops) == 1 else f"frames {first.frame_id}..{p.track.crops[-1].frame_id}"
        where = ", ".join(f"{v:.2f}" for v in p.pelvis[-1])
        print(f"person {k}: {span} box {first.box_index}, {len(p.track.crops)} frame(s)"
              + (" (a single frame, repeated to a 16-frame window)" if len(p.track.crops) == 1 else
                 " (the window repeats the last frame)" if p.repeated else "")
              + f": facing {np.degrees(p.facing_rad[-1]):.1f} deg, height {p.height_m[-1]:.2f} m, pelvis ({where}) m")  # fmt: skip
    print(f"wrote {out}")
    if args.view is not None:
        # lazy: rerun-sdk loads only for --view
        from simlidar.viz.rerun_view import write_real_prediction_recording

        rows = [(c.frame_id, k, c.box.corners(), p.joints[i]) for k, p in enumerate(preds) for i, c in enumerate(p.track.crops)]
        rrd = write_real_prediction_recording(frames, args.view or out.with_suffix(".rrd"), rows)
        print(f"wrote {rrd} (the prediction over the real points); open it with: rerun {rrd}")
    return 0


def _eval_real(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from simlidar.fidelity.report import figure_text
    from lidarcap.eval_real import run_eval_real

    setup = match_setup(args, "lidarcap eval-real")
    report = run_eval_real(args.real, args.ckpt, args.out, setup, args.sensor, args.boxes, None, args.batch_size, args.device)
    a = report["aggregate"]

    def fig(key, digits):
        return figure_text(a[key], digits)

    for line in report["skipped"]:
        print(line)
    print(f"{a['people']} people: heading error {fig('heading_error_deg_median', 1)} deg (simulated {fig('heading_error_deg_median_sim', 1)}, "
          f"chance {a['heading_chance_deg']:.0f}), height error {fig('height_error_m_median', 3)} m (constant "
          f"{fig('height_error_m_constant', 3)}), pelvis {fig('pelvis_distance_m_median', 3)} m -> {args.out}")  # fmt: skip
    return 0


def _stress(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from simlidar.schema import validate
    from lidarcap.checkpoint import load_checkpoint
    from lidarcap.stress import DEFAULT_MOTIONS, StressSpec, format_rows, parse_distances, run_stress

    sensors = [s.strip() for s in args.sensors.split(",") if s.strip()]
    if not sensors:
        raise fail("--sensors", None, "a comma list of sensor presets or sensor YAML paths")
    motions = [m.strip() for m in args.motions.split(",") if m.strip()] if args.motions else list(DEFAULT_MOTIONS)
    body = load_checkpoint(args.ckpt)["config"]["body"]
    spec = validate(StressSpec, {"sensors": sensors, "distances": parse_distances(args.distances), "motions": motions,
                                 "scene": args.scene, "frames": args.frames, "bodies": args.bodies, "seed": args.seed,
                                 "body_model": body}, "lidarcap stress")  # fmt: skip
    rows = run_stress(args.ckpt, spec, args.out, workers=args.workers, device=args.device, batch_size=args.batch_size)
    print(format_rows(rows))
    print(f"wrote {Path(args.out) / 'stress.csv'} and {Path(args.out)}/stress_*.png")
    return 0


def _study(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from lidarcap.study import load_study, run_study

    study = load_study(args.config)
    if args.device:
        study = study.model_copy(update={"device": args.device})
    rows = run_study(study, args.out)
    out = Path(args.out)
    print((out / "study.md").read_text())
    print(f"wrote {out / 'study.csv'} ({len(rows)} rows), {out / 'study.md'} and {out}/study_*.png")
    return 0


def _bench(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    import torch

    from lidarcap.bench import run_bench

    if args.threads:
        torch.set_num_threads(args.threads)
    r = run_bench(args.body, args.device, args.batch_size, args.steps, args.variant, args.width)
    print(f"device {args.device}, threads {torch.get_num_threads()}, batch {args.batch_size} x 16 frames x 512 points, "
          f"variant {args.variant}, width {args.width}")  # fmt: skip
    ref = r["reference"]["train_samples_per_s"]
    print(f"{'grouping':<10} {'train windows/s':>16} {'x reference':>12} {'page faults/step':>17} {'infer frames/s':>15} "
          f"{'train CPU s/step':>17}")  # fmt: skip
    for mode, m in r.items():
        print(f"{mode:<10} {m['train_samples_per_s']:16.2f} {m['train_samples_per_s'] / ref:12.2f} "
              f"{m['page_faults_per_step']:17.0f} {m['infer_frames_per_s']:15.1f} {m['train_cpu_s_per_step']:17.3f}")  # fmt: skip
    return 0


def _curves(args: argparse.Namespace) -> int:
    labels = args.labels.split(",") if args.labels else [Path(r).name for r in args.runs]
    if len(labels) != len(args.runs):
        raise fail("--labels", None, f"{len(args.runs)} comma-separated labels, one per run")
    out = plot_runs({lab: read_log(r) for lab, r in zip(labels, args.runs)}, args.out)
    print(f"wrote {out}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    # lazy: loads torch when the command runs (after main's lidarcap.runtime settings; --help stays light)
    from simlidar.body import load_body
    from lidarcap.lidarhuman26m import TEST_SEQUENCES, TRAIN_SEQUENCES, convert

    body = load_body(args.body)
    for split, seqs in (("train", TRAIN_SEQUENCES), ("test", TEST_SEQUENCES)):
        out = convert(args.root, Path(args.out) / f"lidarcap_{split}.hdf5", seqs, body)
        print(f"wrote {out}")
    return 0


def _device_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", default="cpu", help="torch device: cpu, cuda, cuda:1, ...")
    p.add_argument("--batch-size", type=int, default=8, help="windows of 16 frames per batch (default 8)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lidarcap", description="Train, evaluate and run LiDARCap (CVPR 2022) 3D human pose "
                                "estimation from LiDAR point clouds, on simulated or real LiDARCap-format data.")  # fmt: skip
    p.add_argument("--version", action="version", version=f"lidarcap (simlidar {__version__})")
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train (or resume) a model on DIR/lidarcap_{train,test}.hdf5")
    t.add_argument("--data", required=True, help="folder with lidarcap_train.hdf5 (and lidarcap_test.hdf5 for validation)")
    t.add_argument("--out", required=True, help="run folder (checkpoints, log.csv)")
    t.add_argument("--recipe", choices=sorted(RECIPES), default="official",
                   help="a named set of model and training settings (docs/LIDARCAP.md): official (the released code's, for "
                        "a GPU; default) or cpu (what learns most per minute on 2 CPU cores); the flags below override it")
    t.add_argument("--epochs", type=int, help=f"(recipe: {values('epochs')})")
    t.add_argument("--batch-size", type=int, help=f"(recipe: {values('batch_size')})")
    t.add_argument("--lr", type=float, help=f"Adam's learning rate (recipe: {values('lr')})")
    t.add_argument("--weight-decay", type=float, help=f"(recipe: {values('weight_decay')})")
    t.add_argument("--schedule", choices=["plateau", "cosine"],
                   help=f"plateau: ReduceLROnPlateau on the training loss; cosine: warm-up then cosine per batch (recipe: {values('schedule')})")
    t.add_argument("--warmup-steps", type=int, help=f"cosine warm-up batches (recipe: {values('warmup_steps')})")
    t.add_argument("--windows", type=int, help="train on a random subset of this many windows (seeded by --seed)")
    t.add_argument("--device", default="cpu")
    t.add_argument("--workers", type=int, default=0, help="DataLoader worker processes")
    t.add_argument("--resume", action="store_true", help="continue RUN/last.pt (with its own settings; --epochs may extend it)")
    t.add_argument("--init", help="start from this checkpoint's weights (fine-tuning)")
    t.add_argument("--variant", choices=["full", "pgru"], help=f"full = P++/ST-GCN; pgru = P++/GRU, joints only (recipe: {values('variant')})")
    t.add_argument("--no-smpl-joint-loss", action="store_true", help="ablation: drop the SMPL-joint loss")
    t.add_argument("--predict-trans", action="store_true", help="add a head for the pelvis position (not in the paper)")
    t.add_argument("--augment", action="store_true", default=None,
                   help=f"official augmentation: scale, point dropout, jitter (recipe: {values('augment')})")
    t.add_argument("--body", default="open", help="SMPL layer: 'open' or an SMPL .pkl/.npz path")
    t.add_argument("--width", type=float, help=f"channel multiplier (1.0 = the official sizes; recipe: {values('width')})")
    t.add_argument("--dropout", type=float, help=f"dropout of the frame features and ST-GCN (recipe: {values('dropout')})")
    t.add_argument("--joints", choices=["regressed", "fk"], default="regressed",
                   help="joints of the targets, losses and metrics: regressed (J_regressor x posed vertices, official) or fk")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--no-space-check", action="store_true",
                   help="train even when the estimated checkpoints and logs exceed the free space (docs/LIDARCAP.md)")
    t.set_defaults(func=_train)

    e = sub.add_parser("eval", help="the six metrics of a checkpoint (and the mean-pose baseline)")
    e.add_argument("--ckpt", required=True)
    e.add_argument("--data", required=True, help="a LiDARCap-format HDF5 file, or a folder with lidarcap_<split>.hdf5")
    e.add_argument("--split", default="test", help="which lidarcap_<split>.hdf5 of a --data folder (default test)")
    e.add_argument("--json", help="also write the metrics to this JSON file")
    _device_options(e)
    e.add_argument("--body", help="SMPL layer for scoring (default: the checkpoint's)")
    e.set_defaults(func=_eval)

    r = sub.add_parser("predict", help="poses of every frame of a sequence file or of the people of a real scan -> .npz")
    r.add_argument("--ckpt", required=True)
    r.add_argument("--input", required=True,
                   help="a LiDARCap-format HDF5 or a simlidar sequence file; or a real scan with its people's boxes (a KITTI "
                        "root or velodyne .bin, a point file or .mcap / rosbag2 recording with --boxes, a nuScenes .pcd.bin "
                        "with --boxes INFO.pkl); or a ready crop (.pcd, .ply, .bin, .npy: the person's points alone)")  # fmt: skip
    r.add_argument("--out", required=True, help="output .npz")
    r.add_argument("--person", type=int, default=1, help="instance id of the person in a simlidar sequence")
    r.add_argument("--boxes", help="a real scan's box file (JSON/CSV, or an mmdetection3d info .pkl)")
    r.add_argument("--topic", help="a recording's PointCloud2 topic (default /points or the only one)")
    r.add_argument("--sensor", help="a real scan's device (preset or sensor .yaml) for its rings (default: the one the scan names)")
    r.add_argument("--view", nargs="?", const="", metavar="FILE.rrd",
                   help="also write a Rerun recording: the predicted skeleton beside the ground truth, or over the real "
                        "points (default: OUT with .rrd)")  # fmt: skip
    _device_options(r)
    r.set_defaults(func=_predict)

    er = sub.add_parser("eval-real", help="the sim-to-real report: heading, height and pelvis errors on real people's boxes "
                        "beside their matched simulation (eval_real.md/.png/.json)")  # fmt: skip
    add_real_people_options(er, draws=4, sensor_required=False)
    er.add_argument("--ckpt", required=True)
    er.add_argument("--out", required=True, help="folder for eval_real.md, eval_real.png, eval_real.json")
    _device_options(er)
    er.set_defaults(func=_eval_real)

    s = sub.add_parser("stress", help="score a checkpoint on matched simulated test sets per sensor and distance")
    s.add_argument("--ckpt", required=True)
    s.add_argument("--sensors", required=True, help="comma list of sensor presets (simlidar sensors) or sensor YAML paths")
    s.add_argument("--distances", default="12:28:4", help="start:stop:step (stop included) or a comma list, metres (default 12:28:4)")
    s.add_argument("--motions", help="comma list of library actions (default: walking,waving,boxing,squatting,jumping_jacks,picking_up)")
    s.add_argument("--scene", default="open-field", help="scene name or YAML (default open-field; patio = the paper's scene 1)")
    s.add_argument("--frames", type=int, default=32, help="frames per sequence (default 32)")
    s.add_argument("--bodies", type=int, default=2, help="bodies per motion (body 0 = the mean shape)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--out", required=True, help="output folder (stress.csv, stress_*.png, cached sets/)")
    s.add_argument("--workers", type=int, default=1, help="generation worker processes")
    _device_options(s)
    s.set_defaults(func=_stress)

    # lazy: lidarcap.sweep_eval loads torch, after main's lidarcap.runtime settings
    from lidarcap.sweep_eval import register as register_sweep

    register_sweep(sub)  # lidarcap sweep distance|density --ckpt: simlidar sweep + metrics per setting

    st = sub.add_parser("study", help="the cross-sensor study: train per sensor and on a mix, test every sensor x distance")
    st.add_argument("config", help="study YAML (configs/study-cpu.yaml, configs/study-gpu.yaml)")
    st.add_argument("--out", required=True, help="study folder (resumable: a re-run finishes it)")
    st.add_argument("--device", help="torch device (default: the config's)")
    st.set_defaults(func=_study)

    b = sub.add_parser("bench", help="training samples/s and inference frames/s at the official sizes")
    _device_options(b)
    b.add_argument("--steps", type=int, default=3)
    b.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    b.add_argument("--variant", choices=["full", "pgru"], default="full")
    b.add_argument("--width", type=float, default=1.0, help="channel multiplier (1.0 = the official sizes)")
    b.add_argument("--body", default="open")
    b.set_defaults(func=_bench)

    cu = sub.add_parser("curves", help="learning curves of training runs side by side (PNG)")
    cu.add_argument("runs", nargs="+", help="run folders (each with the log.csv lidarcap train writes)")
    cu.add_argument("--out", required=True, help="output PNG")
    cu.add_argument("--labels", help="comma list of legend labels, one per run (default: the folder names)")
    cu.set_defaults(func=_curves)

    k = sub.add_parser("compile", help="compile lidarcap's and simlidar's kernels for this CPU now (train and eval do it "
                                       "themselves)")
    k.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    k.add_argument("--check", action="store_true", help="compile nothing: list the missing kernels, exit 1 if any")
    k.add_argument("--record", action="store_true",
                   help="(for developers) write lidarcap/kernels.json again from a training epoch of each recipe and an "
                        "evaluation on a small simulated dataset, with an empty numba cache")
    k.add_argument("--out", default=None, help="with --record: the list to write (default: the package's own)")
    k.add_argument("--record-child", action="store_true", help=argparse.SUPPRESS)
    k.set_defaults(func=_compile)

    c = sub.add_parser("convert-lidarhuman26m", help="LiDARHuman26M release folder -> lidarcap_{train,test}.hdf5")
    c.add_argument("--root", required=True, help="the release root (holds labels/3d/...)")
    c.add_argument("--out", required=True, help="output folder")
    c.add_argument("--body", default="open", help="SMPL layer for full_joints (use the real SMPL for official files)")
    c.set_defaults(func=_convert)
    return p


def _compile(args: argparse.Namespace) -> int:
    # lazy: loads numba and the kernel lists when the command runs
    from lidarcap.kernels import KERNELS_FILE, PACKAGES, kernels
    from simlidar.cli.compile import compile_or_check
    from simlidar.kernels import load_kernels, merged

    if args.record:
        return _record(Path(args.out or KERNELS_FILE), args.record_child, PACKAGES)
    # a simlidar kernel in both lists (the body's skinning) keeps the signatures of both
    return compile_or_check("lidarcap compile", merged([load_kernels(), kernels()]), args.workers, args.check)


def _record(out: Path, child: bool, packages: tuple[str, ...]) -> int:
    """The list written again by a child process with an empty numba cache (numba reads
    NUMBA_CACHE_DIR at import): a small dataset (the demo's config, 1.6 s a shard) generated, one
    epoch of each recipe trained and evaluated, the kernels of ``packages`` they called kept."""
    # lazy: loads numba when the command runs
    from simlidar.cli.demo import DEMO_CONFIG
    from simlidar.kernels import record, record_in_child, write_kernels

    if not child:
        rc = record_in_child([sys.executable, "-c", "import sys; from lidarcap.cli import main; sys.exit(main(sys.argv[1:]))",
                              "compile", "--record", "--record-child", "--out", str(out)])
        if rc == 0:
            print(f"wrote {out}")
        return rc

    def run() -> None:
        with tempfile.TemporaryDirectory() as tmp:
            config, data = Path(tmp) / "data.json", Path(tmp) / "data"
            config.write_text(json.dumps({**DEMO_CONFIG, "duration_s": 1.6}))
            # in its own process: only what training and evaluation call is recorded here
            subprocess.run([sys.executable, "-m", "simlidar", "generate", str(config), "--out", str(data), "--workers", "1"],
                           check=True, stdout=subprocess.DEVNULL)
            for recipe in sorted(RECIPES):
                run_dir = Path(tmp) / recipe
                _run_train(build_parser().parse_args(["train", "--data", str(data), "--out", str(run_dir), "--epochs", "1",
                                                      "--recipe", recipe]))
                _run_eval(build_parser().parse_args(["eval", "--ckpt", str(run_dir / "last.pt"), "--data", str(data)]))

    write_kernels(record(run, packages), out)
    return 0


def main(argv: list[str] | None = None) -> int:
    runtime.prefer_passive_wait()  # before anything loads torch (lidarcap.runtime says why)
    runtime.keep_freed_memory()
    args = build_parser().parse_args(argv)
    resume = {"train": "checkpoints on disk are complete; re-run with --resume",
              "stress": "finished sets are kept; re-run the same command to finish",
              "study": "finished steps are kept; re-run the same command to finish"}
    return run_command("lidarcap", args, resume.get(args.command, "nothing half-written is left"))


if __name__ == "__main__":
    sys.exit(main())
