"""Write vrufeat/datasets/data/vtest_clip_det.txt: the default detector's boxes on the clip.

The detector is the one ``python -m vrufeat predict`` runs without ``--detections``
(``vrufeat.video.ForegroundDetector()``: HOG on the moving parts of the frames, with
the box cut to the person), so that the bundled file gives what the command line
would find where OpenCV has no HOG detector.

Usage: python scripts/make_clip_detections.py
"""

from vrufeat.datasets import load_sample_video
from vrufeat.video import ForegroundDetector, read_frames


def main():
    clip, out = load_sample_video(return_detections=True)
    detector = ForegroundDetector()
    lines = []
    for frame, image in read_frames(clip):
        boxes, scores = detector.detect(image, frame)
        for (x1, y1, x2, y2), score in zip(boxes, scores):
            # MOT Challenge det.txt: frames from 1, -1 for the id, the box's corner and size.
            lines.append(f"{frame + 1},-1,{x1:.1f},{y1:.1f},{x2 - x1:.1f},{y2 - y1:.1f},"
                         f"{score:.3f},-1,-1,-1")
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out} ({len(lines)} detections)")


if __name__ == "__main__":
    main()
