"""Colour palettes (BGR, 8-bit) the scene builders draw from: floors, walls, clothes, trousers."""

from __future__ import annotations

__all__ = ["FLOORS_BGR", "WALLS_BGR", "CLOTHES_BGR", "TROUSERS_BGR", "SKIN_BGR"]

# floor base colours: grey, beige, warm wood, blue-grey carpet, green-grey linoleum
FLOORS_BGR = ((150, 158, 165), (150, 178, 195), (95, 125, 160), (140, 120, 105), (125, 150, 135))
WALLS_BGR = ((205, 215, 220), (170, 200, 225), (200, 185, 150), (150, 190, 165), (120, 140, 190), (215, 205, 235))
CLOTHES_BGR = (
    (40, 40, 160),
    (150, 60, 40),
    (40, 120, 40),
    (30, 30, 30),
    (210, 210, 210),
    (60, 160, 200),
    (120, 50, 120),
    (90, 90, 90),
    (160, 130, 60),
    (30, 60, 110),
)
TROUSERS_BGR = ((60, 40, 30), (30, 30, 30), (110, 80, 50), (80, 80, 80), (60, 90, 120), (140, 140, 140))
SKIN_BGR = ((110, 140, 190), (90, 120, 170), (60, 85, 125), (140, 170, 215))
