//! Reads a plot back and finds its traces: the pixels of one trace colour inside one panel. A
//! blank image, a frame without data or a trace drawn in the wrong panel or time span fails.

#![allow(dead_code)]

use plotters::style::RGBColor;
use std::ops::Range;
use std::path::Path;

/// Height of the title strip above the panels [px] (the title's 30 px font and its margin).
const TITLE_PX: u32 = 45;

pub struct Image {
    pub width: u32,
    pub height: u32,
    rgb: Vec<[u8; 3]>,
}

pub fn read_png(path: &Path) -> Image {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected PNG colour type {other:?}"),
    };
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let rgb = buf[..info.buffer_size()].chunks(channels).map(|p| [p[0], p[1], p[2]]).collect();
    Image { width: info.width, height: info.height, rgb }
}

impl Image {
    /// Rows of panel `index` of `count`, which split the image below the title evenly.
    pub fn panel_rows(&self, index: u32, count: u32) -> Range<u32> {
        let h = (self.height - TITLE_PX) / count;
        TITLE_PX + index * h..TITLE_PX + (index + 1) * h
    }

    /// Every pixel of exactly `color` within `rows`, as (x, y).
    pub fn pixels(&self, color: RGBColor, rows: Range<u32>) -> Vec<(u32, u32)> {
        let want = [color.0, color.1, color.2];
        rows.flat_map(|y| (0..self.width).map(move |x| (x, y)))
            .filter(|&(x, y)| self.rgb[(y * self.width + x) as usize] == want)
            .collect()
    }

    /// Per column, the mean row of `color`'s pixels in `rows` (None where it has none).
    pub fn trace(&self, color: RGBColor, rows: Range<u32>) -> Vec<Option<f64>> {
        let mut sum = vec![(0.0, 0u32); self.width as usize];
        for (x, y) in self.pixels(color, rows) {
            sum[x as usize].0 += y as f64;
            sum[x as usize].1 += 1;
        }
        sum.into_iter().map(|(s, n)| (n > 0).then(|| s / n as f64)).collect()
    }
}

/// The columns a trace covers: first, last, and how many in between have its colour.
pub fn span(trace: &[Option<f64>]) -> (usize, usize, usize) {
    let drawn: Vec<usize> = trace.iter().enumerate().filter(|(_, v)| v.is_some()).map(|(x, _)| x).collect();
    assert!(!drawn.is_empty(), "the trace is not drawn at all");
    (drawn[0], drawn[drawn.len() - 1], drawn.len())
}
