"""Contact sheets: rows of images side by side with column titles, for looking at results."""

from __future__ import annotations

import cv2
import numpy as np


def contact_sheet(rows: list[list[np.ndarray]], titles: list[str], *, height: int = 200, gap: int = 4) -> np.ndarray:
    """One (H, W, 3) uint8 RGB image: each row's images scaled to ``height`` px high, a title
    band on top. ``rows``: lists of (h, w, 3) uint8 RGB images, the same number per row."""
    def scaled(im: np.ndarray) -> np.ndarray:
        return cv2.resize(im, (max(1, round(im.shape[1] * height / im.shape[0])), height), interpolation=cv2.INTER_AREA)

    lines = [[scaled(im) for im in row] for row in rows]
    widths = [max(line[c].shape[1] for line in lines) for c in range(len(titles))]
    band = 28
    total_w = sum(widths) + gap * (len(widths) + 1)
    total_h = band + len(lines) * (height + gap) + gap
    sheet = np.full((total_h, total_w, 3), 255, np.uint8)
    x = gap
    for c, title in enumerate(titles):
        cv2.putText(sheet, title, (x + 4, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (30, 30, 30), 1, cv2.LINE_AA)
        y = band
        for line in lines:
            im = line[c]
            sheet[y : y + height, x : x + im.shape[1]] = im
            y += height + gap
        x += widths[c] + gap
    return sheet
