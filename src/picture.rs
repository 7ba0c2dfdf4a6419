//! The static picture of one configuration (`structure --png`): disks of diameter σ in box
//! coordinates coloured by ψ₆ ([`psi6_colour`]), the box outline and a legend, as an 8-bit RGB
//! PNG. Drawn with plotters' bitmap backend into memory and encoded with `png`, so it needs no GPU,
//! no display and no system fonts: the text uses a subset of DejaVu Sans compiled into the binary
//! (`assets/fonts/`), which also makes the bytes the same on every machine.

use anyhow::{anyhow, Result};
use helfand_analysis::psi6_colour;
use nalgebra::Complex;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::io::Write;

/// Default width of the picture in pixels (`--png-size`).
pub const DEFAULT_PICTURE_WIDTH_PX: u32 = 800;
/// Narrowest and widest picture accepted: below 500 px the legend text does not fit, above 8000 px
/// the image would need hundreds of MB of memory.
pub const PICTURE_WIDTH_RANGE_PX: std::ops::RangeInclusive<u32> = 500..=8000;
/// Most pixels a picture may have: that of the widest picture of the most elongated box the
/// default triangular start makes (8000 px wide, L_y = 2 L_x; about 390 MB of RGB). A box made
/// much taller by `--cells` would otherwise need gigabytes at any accepted width.
pub const MAX_PICTURE_PIXELS: u64 =
    8000 * (2 * MARGIN_PX as u64 + 2 * (8000 - 2 * MARGIN_PX as u64) + LEGEND_PX as u64);
/// White margin around the box, in pixels.
const MARGIN_PX: u32 = 10;
/// Height of the legend band below the box, in pixels.
const LEGEND_PX: u32 = 100;

/// The DejaVu Sans subset compiled into the library ([`helfand_study::FONT_DEJAVU_SANS_SUBSET`]).
static FONT: &[u8] = helfand_study::FONT_DEJAVU_SANS_SUBSET;

/// One configuration to draw. Lengths in σ.
pub struct Picture<'a> {
    pub positions: &'a [[f64; 2]],
    pub box_size: [f64; 2],
    /// ψ₆ of each disk, in the order of `positions`.
    pub psi6: &'a [Complex<f64>],
    /// The first two legend lines (N, ν, Ψ₆; the time).
    pub caption: [String; 2],
}

/// Width and height in pixels of a picture `width_px` wide of a box `box_size`: the box spans the
/// width less a margin of 10 px on each side, keeps its aspect ratio, and a 100 px legend band
/// follows below it.
pub fn picture_size(width_px: u32, box_size: [f64; 2]) -> (u32, u32) {
    let box_width_px = width_px - 2 * MARGIN_PX;
    let box_height_px = (f64::from(box_width_px) * box_size[1] / box_size[0]).round() as u32;
    (width_px, MARGIN_PX + box_height_px + MARGIN_PX + LEGEND_PX)
}

/// Draws `picture` `width_px` wide ([`picture_size`]) and writes it to `out` as a PNG.
pub fn write_png(picture: &Picture, width_px: u32, out: &mut impl Write) -> Result<()> {
    let (width, height) = picture_size(width_px, picture.box_size);
    let mut rgb = vec![255u8; width as usize * height as usize * 3];
    draw(picture, (width, height), &mut rgb)?;
    let mut encoder = png::Encoder::new(out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // flat-coloured disks compress well; the smaller file is worth the few ms
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&rgb)?;
    writer.finish()?;
    Ok(())
}

fn draw(picture: &Picture, (width, height): (u32, u32), rgb: &mut [u8]) -> Result<()> {
    register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| anyhow!("the built-in font does not load"))?;
    let failed = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the picture: {e}");
    let root = BitMapBackend::with_buffer(rgb, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(failed)?;

    let [lx, ly] = picture.box_size;
    let left = MARGIN_PX as i32;
    let top = MARGIN_PX as i32;
    let box_width_px = width - 2 * MARGIN_PX;
    let box_height_px = height - 2 * MARGIN_PX - LEGEND_PX;
    let scale = f64::from(box_width_px) / lx;
    // y up as in the simulation (pixel rows count down), so angles in the picture are the bond
    // angles arg ψ₆ / 6 refers to
    let to_pixel = |x: f64, y: f64| {
        (
            f64::from(left) + x * scale,
            f64::from(top) + (ly - y) * scale,
        )
    };
    let right = left + box_width_px as i32;
    let bottom = top + box_height_px as i32;
    // every pixel whose centre lies within σ/2 of a disk's centre, cut at the box: exact
    // geometry at any size (plotters' circles have whole-pixel radii, which at a few pixels per σ
    // makes touching disks overlap), and flat colours that compress well
    let radius_px = 0.5 * scale;
    for (p, &psi6) in picture.positions.iter().zip(picture.psi6) {
        let [r, g, b] = psi6_colour(psi6);
        let colour = RGBColor(r, g, b);
        let (x, y) = (p[0].rem_euclid(lx), p[1].rem_euclid(ly));
        // a disk across an edge shows on both sides (periodic images)
        let shifts = |c: f64, l: f64| {
            let mut s = vec![0.0];
            if c < 0.5 {
                s.push(l);
            }
            if c > l - 0.5 {
                s.push(-l);
            }
            s
        };
        for dx in shifts(x, lx) {
            for dy in shifts(y, ly) {
                let (cx, cy) = to_pixel(x + dx, y + dy);
                let rows = (cy - radius_px).floor() as i32..(cy + radius_px).ceil() as i32 + 1;
                let columns = (cx - radius_px).floor() as i32..(cx + radius_px).ceil() as i32 + 1;
                for py in rows.start.max(top)..rows.end.min(bottom) {
                    for px in columns.start.max(left)..columns.end.min(right) {
                        let (ex, ey) = (f64::from(px) + 0.5 - cx, f64::from(py) + 0.5 - cy);
                        if ex * ex + ey * ey <= radius_px * radius_px {
                            root.draw_pixel((px, py), &colour).map_err(failed)?;
                        }
                    }
                }
            }
        }
    }
    root.draw(&Rectangle::new(
        [(left - 1, top - 1), (right, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(failed)?;

    // legend: the colour map as a swatch (arg ψ₆ across, |ψ₆| up), then what it means
    let swatch_top = bottom + MARGIN_PX as i32 + 4;
    let (swatch_width, swatch_height) = (96, 60);
    for column in 0..swatch_width {
        let arg = -std::f64::consts::PI
            + std::f64::consts::TAU * (f64::from(column) + 0.5) / f64::from(swatch_width);
        for row in 0..swatch_height {
            let modulus = 1.0 - (f64::from(row) + 0.5) / f64::from(swatch_height);
            let [r, g, b] = psi6_colour(Complex::from_polar(modulus, arg));
            root.draw_pixel((left + column, swatch_top + row), &RGBColor(r, g, b))
                .map_err(failed)?;
        }
    }
    let small = ("sans-serif", 11).into_font().color(&BLACK);
    let text = ("sans-serif", 12).into_font().color(&BLACK);
    let below_swatch = swatch_top + swatch_height + 2;
    let beside_swatch = left + swatch_width + 3;
    for (label, at) in [
        ("−180°", (left - 2, below_swatch)),
        ("arg ψ₆", (left + 32, below_swatch)),
        ("180°", (left + swatch_width - 20, below_swatch)),
        ("1", (beside_swatch, swatch_top)),
        ("|ψ₆|", (beside_swatch, swatch_top + swatch_height / 2 - 6)),
        ("0", (beside_swatch, swatch_top + swatch_height - 11)),
    ] {
        root.draw_text(label, &small, at).map_err(failed)?;
    }
    let text_left = beside_swatch + 32;
    let lines = [
        picture.caption[0].as_str(),
        picture.caption[1].as_str(),
        "hue: arg ψ₆, the 6-fold bond angle (60° turns: same hue)",
        "brightness: |ψ₆| (black: no 6-fold order)",
        &format!("disks of diameter σ, periodic box {lx:.2} σ × {ly:.2} σ"),
    ];
    for (k, line) in lines.iter().enumerate() {
        root.draw_text(line, &text, (text_left, swatch_top - 2 + 15 * k as i32))
            .map_err(failed)?;
    }
    root.present().map_err(failed)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The RGB of pixel (x, y) of a `width`-wide buffer.
    fn pixel(rgb: &[u8], width: u32, (x, y): (u32, u32)) -> [u8; 3] {
        let at = 3 * (y * width + x) as usize;
        [rgb[at], rgb[at + 1], rgb[at + 2]]
    }

    #[test]
    fn disks_sit_at_their_box_coordinates_in_their_colour_and_wrap_across_edges() {
        // a 10 σ × 5 σ box, 500 px wide: 48 px per σ, the box 240 px high
        let box_size = [10.0, 5.0];
        let (width, height) = picture_size(500, box_size);
        assert_eq!((width, height), (500, 10 + 240 + 10 + 100));
        let green = Complex::from_polar(1.0, 120f64.to_radians());
        let blue = Complex::from_polar(1.0, -120f64.to_radians());
        // one disk in the middle, one straddling the left edge (x = 0.2 σ) near the bottom
        let positions = [[5.0, 2.5], [0.2, 1.0]];
        let psi6 = [green, blue];
        let picture = Picture {
            positions: &positions,
            box_size,
            psi6: &psi6,
            caption: ["N = 2".to_string(), "t = 0".to_string()],
        };
        let mut rgb = vec![255u8; width as usize * height as usize * 3];
        draw(&picture, (width, height), &mut rgb).unwrap();
        let scale = 48.0;
        // box (x, y) → pixel: 10 px margin, y up
        let at = |x: f64, y: f64| {
            (
                (10.0 + x * scale) as u32,
                (10.0 + (box_size[1] - y) * scale) as u32,
            )
        };
        assert_eq!(pixel(&rgb, width, at(5.0, 2.5)), [0, 255, 0]);
        // radius σ/2: inside at 0.45 σ from the centre, outside (white) at 0.55 σ
        assert_eq!(pixel(&rgb, width, at(5.45, 2.5)), [0, 255, 0]);
        assert_eq!(pixel(&rgb, width, at(5.0, 2.5 + 0.55)), [255, 255, 255]);
        // the edge disk shows on both sides of the box
        assert_eq!(pixel(&rgb, width, at(0.1, 1.0)), [0, 0, 255]);
        assert_eq!(pixel(&rgb, width, at(9.9, 1.0)), [0, 0, 255]);
        assert_eq!(pixel(&rgb, width, at(9.5, 1.0)), [255, 255, 255]);
        // nothing of it in the left margin, which stays white up to the black outline
        assert_eq!(pixel(&rgb, width, (3, at(0.0, 1.0).1)), [255, 255, 255]);
        assert_eq!(pixel(&rgb, width, (9, at(0.0, 1.0).1)), [0, 0, 0]);
    }
}
