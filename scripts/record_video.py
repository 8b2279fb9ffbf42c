"""Record an MP4 of one episode, headless (MUJOCO_GL=egl by default).

The curve, the target (red) and the EE are visible. The operator pushes the
hand towards the target (baselines.ProportionalOperator).

    python scripts/record_video.py --env vf_envs/TargetFollowing-v1 --updater lqt --seconds 20 --out reports/video.mp4
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402

import vf_envs  # noqa: E402
from baselines.proportional import ProportionalOperator  # noqa: E402
from vf_envs._io import make_shareable  # noqa: E402
from vf_envs.errors import VFError  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default=vf_envs.ENV_IDS[1], choices=vf_envs.ENV_IDS)
    parser.add_argument("--updater", default="lqt", help="gn, lqt, vm, gc or any registered updater")
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated duration")
    parser.add_argument("--camera", default=None,
                        help="the task's own view (default), or face, oblique, front, side, top")  # fmt: skip
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("reports/video.mp4"))
    args = parser.parse_args(argv)
    if args.seconds <= 0:
        parser.error("--seconds must be > 0")
    try:
        import imageio.v2 as imageio
    except ImportError:
        parser.exit(2, "error: recording needs imageio and imageio-ffmpeg: pip install 'vf-envs[video]'\n")
    try:
        env = gym.make(args.env, updater=args.updater, render_mode="rgb_array", camera=args.camera,
                       width=args.width, height=args.height)  # fmt: skip
    except VFError as exc:
        parser.exit(2, f"error: {exc}\n")
    operator = ProportionalOperator(hand_reach=env.unwrapped.hand_reach)
    fps = env.metadata["render_fps"]
    obs, _ = env.reset(seed=args.seed)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".mp4", dir=args.out.parent)
    os.close(fd)
    try:
        with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
            for _ in range(int(args.seconds * fps)):
                writer.append_data(env.render())
                obs, _, terminated, truncated, info = env.step(operator.predict(obs)[0])
                if terminated or truncated:
                    break
        make_shareable(tmp)  # mkstemp's 0600 would make the video unreadable to others
        os.replace(tmp, args.out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        env.close()
    print(f"wrote {args.out} ({info['time']:.1f} s simulated, last tracking error {100 * info['tracking_error']:.1f} cm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
