"""The sample character's texture atlas, drawn with Pillow: bands of shoes, trousers, shirt, skin, and a face."""

from __future__ import annotations

from PIL import Image, ImageDraw

# texture bands (v ranges) of the atlas
SHOE, TROUSERS, SHIRT, SKIN = (0.0, 0.12), (0.12, 0.45), (0.45, 0.75), (0.75, 1.0)



def draw_texture(size: int = 512) -> Image.Image:
    """The atlas: shoes, trousers, shirt and skin bands (v up), a face on the head's front."""
    img = Image.new("RGB", (size, size))
    d = ImageDraw.Draw(img)

    def band(v_range, colour):
        top, bottom = int((1 - v_range[1]) * size), int((1 - v_range[0]) * size)
        d.rectangle([0, top, size, bottom], fill=colour)
        return top, bottom

    band(SHOE, (60, 38, 24))
    t, b = band(TROUSERS, (44, 72, 140))
    for x in range(0, size, 16):
        d.line([x, t, x, b], fill=(38, 62, 122))
    t, b = band(SHIRT, (196, 48, 44))
    for y in range(t + 10, b, 24):
        d.rectangle([0, y, size, y + 5], fill=(230, 200, 60))
    band(SKIN, (236, 188, 150))
    # the torso tube maps y 148..175 cm (neck to crown) to v 0.75..1.0; its front (+z) is u = 0.5
    def at(u, y_cm):
        return int(u * size), int((1 - (SKIN[0] + (y_cm - 148) / 27 * (SKIN[1] - SKIN[0]))) * size)

    hair = (70, 44, 26)
    d.rectangle([0, at(0, 175.5)[1], size, at(0, 171)[1]], fill=hair)
    d.rectangle([0, at(0, 175.5)[1], int(0.32 * size), at(0, 163)[1]], fill=hair)
    d.rectangle([int(0.68 * size), at(0, 175.5)[1], size, at(0, 163)[1]], fill=hair)
    for u in (0.46, 0.54):
        x, y = at(u, 166.5)
        d.ellipse([x - 8, y - 6, x + 8, y + 6], fill=(255, 255, 255))
        d.ellipse([x - 4, y - 4, x + 4, y + 4], fill=(40, 30, 70))
    x0, y0 = at(0.47, 160.5)
    x1, y1 = at(0.53, 159.5)
    d.rectangle([x0, y0, x1, y1], fill=(160, 50, 50))
    return img
