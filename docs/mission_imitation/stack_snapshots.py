"""The README's second figure: the learned swarm's Fig. 6-style snapshots above the relay's
(``network.py`` draws each; this stacks them with a label).

    python docs/mission_imitation/stack_snapshots.py
"""

from pathlib import Path

from PIL import Image, ImageDraw

HERE = Path(__file__).parent
ROWS = (
    (
        "snapshots_mission_MAT_taught.png",
        "MAT (pretrained/mission_slots), taught by the relay, observing its slots",
    ),
    ("snapshots_mission_relay.png", "the scripted relay"),
)


def main() -> None:
    images = [Image.open(HERE / name).convert("RGB") for name, _ in ROWS]
    band = 56
    width = max(im.width for im in images)
    out = Image.new("RGB", (width, sum(im.height + band for im in images)), "white")
    y = 0
    draw = ImageDraw.Draw(out)
    for im, (_, label) in zip(images, ROWS, strict=True):
        draw.text((20, y + 8), label, fill="black", font_size=26)
        out.paste(im, (0, y + band))
        y += im.height + band
    out.save(HERE / "mission_snapshots.png")
    print(HERE / "mission_snapshots.png")


if __name__ == "__main__":
    main()
