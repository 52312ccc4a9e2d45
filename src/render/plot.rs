//! The one drawing surface every picture uses: a world->pixel [`View`] with equal aspect,
//! primitives in world units (polygons, polylines, markers, point clouds), and the frame
//! drawn last (axes, ticks, labels, title, legend), so no figure repeats any of it.

use super::text::{GLYPH, draw_text, text_width};
use super::{AXIS, BACKGROUND, LEGEND_EDGE, Rgb, TEXT};
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, PremultipliedColorU8,
    Rect, Stroke, Transform,
};

/// Pixel size, margins and text sizes of one kind of picture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    /// Margins around the axes box in pixels: left, top, right, bottom. The legend, if any,
    /// lives in the right margin so it never hides data.
    pub insets: [u32; 4],
    /// Integer scales of the 8x8 font.
    pub title_scale: u32,
    pub label_scale: u32,
    pub tick_scale: u32,
}

/// Plots of the working area (tiles, results, generator).
pub const AREA_LAYOUT: Layout = Layout {
    width: 1000,
    height: 520,
    insets: [72, 36, 230, 52],
    title_scale: 2,
    label_scale: 2,
    tick_scale: 1,
};

/// Arm plots: taller, since their range reaches down to the base at the origin.
pub const ARM_LAYOUT: Layout = Layout {
    height: 600,
    ..AREA_LAYOUT
};

/// GIF frames: small, no legend, to keep the animation's file size modest.
pub const GIF_LAYOUT: Layout = Layout {
    width: 480,
    height: 360,
    insets: [58, 24, 10, 38],
    title_scale: 1,
    label_scale: 1,
    tick_scale: 1,
};

/// World -> pixel transform of one picture: the same scale on both axes, the axes box
/// filling the space the layout leaves (the less constraining axis shows more than asked).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub width: u32,
    pub height: u32,
    /// World range shown by the axes box.
    pub x: [f64; 2],
    pub y: [f64; 2],
    /// Pixels per world unit.
    pub scale: f64,
    /// Axes box in pixels: left, top, right, bottom.
    pub rect: [f64; 4],
}

impl View {
    /// The view of `layout` that shows at least `x` x `y`, centred.
    pub fn fit(layout: &Layout, x: [f64; 2], y: [f64; 2]) -> Self {
        let [l, t, r, b] = layout.insets.map(f64::from);
        let w = (layout.width as f64 - l - r).max(1.0);
        let h = (layout.height as f64 - t - b).max(1.0);
        let (dx, dy) = ((x[1] - x[0]).max(1e-9), (y[1] - y[0]).max(1e-9));
        let scale = (w / dx).min(h / dy);
        let (cx, cy) = ((x[0] + x[1]) / 2.0, (y[0] + y[1]) / 2.0);
        let (hx, hy) = (w / scale / 2.0, h / scale / 2.0);
        Self {
            width: layout.width,
            height: layout.height,
            x: [cx - hx, cx + hx],
            y: [cy - hy, cy + hy],
            scale,
            rect: [l, t, l + w, t + h],
        }
    }

    /// Pixel coordinates (x right, y down; pixel (i, j) spans [i, i+1) x [j, j+1)).
    pub fn to_px(&self, p: [f64; 2]) -> [f32; 2] {
        [
            (self.rect[0] + (p[0] - self.x[0]) * self.scale) as f32,
            (self.rect[1] + (self.y[1] - p[1]) * self.scale) as f32,
        ]
    }

    /// The pixel (column, row) containing world point `p`, if it lies in the image.
    pub fn pixel(&self, p: [f64; 2]) -> Option<(u32, u32)> {
        let [x, y] = self.to_px(p);
        let inside = x >= 0.0 && y >= 0.0 && x < self.width as f32 && y < self.height as f32;
        inside.then(|| (x.floor() as u32, y.floor() as u32))
    }
}

/// Marker shapes; all but the filled ones are outlines, so overlapping markers stay visible.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Cross,
    Plus,
    Circle,
    Square,
    Triangle,
    Diamond,
}

/// What a legend row shows beside its label.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LegendKey {
    Marker(Marker, Rgb),
    /// A line of this colour, pixel width and opacity.
    Line(Rgb, f32, f32),
    /// A filled square, as for areas (tiles, obstacles).
    Patch(Rgb),
    /// A small square, as for point clouds.
    Dot(Rgb),
}

/// A picture being drawn: content first, then [`Plot::finish`] adds the frame.
#[derive(Clone)]
pub struct Plot {
    view: View,
    layout: Layout,
    title: String,
    legend: Vec<(LegendKey, String)>,
    /// The horizontal and vertical axes' names.
    axes: [&'static str; 2],
    pixmap: Pixmap,
}

fn paint(c: Rgb, alpha: f32) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(
        c[0],
        c[1],
        c[2],
        (alpha.clamp(0.0, 1.0) * 255.0).round() as u8,
    ));
    p.anti_alias = true;
    p
}

fn stroke(width: f32) -> Stroke {
    Stroke {
        width,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    }
}

fn finite(p: [f32; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// Path through pixel points; a non-finite point breaks the line instead of poisoning it.
fn px_path(pts: impl IntoIterator<Item = [f32; 2]>, closed: bool) -> Option<Path> {
    let mut pb = PathBuilder::new();
    let mut pen_down = false;
    for p in pts {
        if !finite(p) {
            pen_down = false;
            continue;
        }
        if pen_down {
            pb.line_to(p[0], p[1]);
        } else {
            pb.move_to(p[0], p[1]);
            pen_down = true;
        }
    }
    if closed {
        pb.close();
    }
    pb.finish()
}

fn marker_path(m: Marker, [x, y]: [f32; 2], s: f32) -> Option<Path> {
    if !finite([x, y]) {
        return None;
    }
    let mut pb = PathBuilder::new();
    let poly = |pb: &mut PathBuilder, pts: &[[f32; 2]]| {
        pb.move_to(x + pts[0][0], y + pts[0][1]);
        for p in &pts[1..] {
            pb.line_to(x + p[0], y + p[1]);
        }
        pb.close();
    };
    match m {
        Marker::Cross => {
            pb.move_to(x - s, y - s);
            pb.line_to(x + s, y + s);
            pb.move_to(x - s, y + s);
            pb.line_to(x + s, y - s);
        }
        Marker::Plus => {
            pb.move_to(x - s, y);
            pb.line_to(x + s, y);
            pb.move_to(x, y - s);
            pb.line_to(x, y + s);
        }
        Marker::Circle => pb.push_circle(x, y, s),
        Marker::Square => {
            let h = 0.85 * s;
            poly(&mut pb, &[[-h, -h], [h, -h], [h, h], [-h, h]]);
        }
        Marker::Triangle => poly(&mut pb, &[[0.0, -1.15 * s], [s, 0.8 * s], [-s, 0.8 * s]]),
        Marker::Diamond => poly(
            &mut pb,
            &[[0.0, -1.2 * s], [s, 0.0], [0.0, 1.2 * s], [-s, 0.0]],
        ),
    }
    pb.finish()
}

/// Tick spacing from {1, 2, 5} x 10^k giving about ten ticks over `span`.
pub fn tick_step(span: f64) -> f64 {
    let raw = (span / 10.0).max(1e-12);
    let e = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * e)
        .find(|&s| s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * e)
}

/// Multiples of `step` within `range`.
pub fn ticks(range: [f64; 2], step: f64) -> Vec<f64> {
    let first = (range[0] / step - 1e-9).ceil() as i64;
    let last = (range[1] / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil() as usize
    };
    // `+ 0.0` turns -0 into 0.
    format!("{:.*}", decimals, v + 0.0)
}

impl Plot {
    /// A white picture of `layout` seen through `view`.
    pub fn new(layout: Layout, view: View, title: impl Into<String>) -> Self {
        let mut pixmap = Pixmap::new(layout.width, layout.height).expect("layout size is positive");
        pixmap.fill(Color::from_rgba8(
            BACKGROUND[0],
            BACKGROUND[1],
            BACKGROUND[2],
            255,
        ));
        Self {
            view,
            layout,
            title: title.into(),
            legend: Vec::new(),
            axes: ["x", "y"],
            pixmap,
        }
    }

    /// Names the axes (x and y unless set).
    pub fn set_axes(&mut self, names: [&'static str; 2]) {
        self.axes = names;
    }

    pub fn view(&self) -> &View {
        &self.view
    }

    pub fn set_title(&mut self, title: impl Into<String>) {
        self.title = title.into();
    }

    fn fill_px(&mut self, path: Option<Path>, c: Rgb, alpha: f32) {
        if let Some(path) = path {
            let paint = paint(c, alpha);
            self.pixmap.fill_path(
                &path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    fn stroke_px(&mut self, path: Option<Path>, c: Rgb, alpha: f32, width: f32) {
        if let Some(path) = path {
            let paint = paint(c, alpha);
            self.pixmap
                .stroke_path(&path, &paint, &stroke(width), Transform::identity(), None);
        }
    }

    /// A filled polygon given by its vertices in world units.
    pub fn fill_polygon(&mut self, pts: &[[f64; 2]], c: Rgb, alpha: f32) {
        let path = px_path(pts.iter().map(|&p| self.view.to_px(p)), true);
        self.fill_px(path, c, alpha);
    }

    /// Rectangles [x0, y0, x1, y1] filled as one path, so abutting edges leave no seams.
    pub fn fill_rects(&mut self, rects: impl IntoIterator<Item = [f64; 4]>, c: Rgb) {
        let mut pb = PathBuilder::new();
        for [x0, y0, x1, y1] in rects {
            let ([l, t], [r, b]) = (self.view.to_px([x0, y1]), self.view.to_px([x1, y0]));
            if let Some(rect) = Rect::from_ltrb(l, t, r, b) {
                pb.push_rect(rect);
            }
        }
        self.fill_px(pb.finish(), c, 1.0);
    }

    /// Separate line segments stroked as one path (grid lines).
    pub fn segments(
        &mut self,
        segs: impl IntoIterator<Item = ([f64; 2], [f64; 2])>,
        c: Rgb,
        width: f32,
    ) {
        let mut pb = PathBuilder::new();
        for (a, b) in segs {
            let (a, b) = (self.view.to_px(a), self.view.to_px(b));
            if finite(a) && finite(b) {
                pb.move_to(a[0], a[1]);
                pb.line_to(b[0], b[1]);
            }
        }
        self.stroke_px(pb.finish(), c, 1.0, width);
    }

    /// A polyline (one path, so a translucent line does not darken where it bends).
    pub fn polyline(&mut self, pts: &[[f64; 2]], c: Rgb, alpha: f32, width: f32, closed: bool) {
        let path = px_path(pts.iter().map(|&p| self.view.to_px(p)), closed);
        self.stroke_px(path, c, alpha, width);
    }

    /// A marker of half-size `size` pixels, outlined with `width` pixels.
    pub fn marker(&mut self, p: [f64; 2], m: Marker, c: Rgb, size: f32, width: f32) {
        let path = marker_path(m, self.view.to_px(p), size);
        self.stroke_px(path, c, 1.0, width);
    }

    /// A filled disc of `radius` pixels.
    pub fn disc(&mut self, p: [f64; 2], radius: f32, c: Rgb, alpha: f32) {
        let [x, y] = self.view.to_px(p);
        if finite([x, y]) {
            self.fill_px(PathBuilder::from_circle(x, y, radius), c, alpha);
        }
    }

    /// Opaque squares of `size` pixels, written straight into the pixels: fast enough for
    /// the hundreds of thousands of pooled samples, clipped to the axes box.
    pub fn dots(&mut self, pts: impl IntoIterator<Item = [f64; 2]>, c: Rgb, size: u32) {
        let colour = PremultipliedColorU8::from_rgba(c[0], c[1], c[2], 255)
            .expect("opaque colours are valid premultiplied colours");
        let [l, t, r, b] = self.view.rect.map(|v| v as i64);
        let w = self.pixmap.width() as i64;
        let half = size as f32 / 2.0;
        let pixels = self.pixmap.pixels_mut();
        for p in pts {
            let [x, y] = self.view.to_px(p);
            if !finite([x, y]) {
                continue;
            }
            let (x0, y0) = ((x - half).round() as i64, (y - half).round() as i64);
            for py in y0.max(t)..(y0 + size as i64).min(b) {
                for px in x0.max(l)..(x0 + size as i64).min(r) {
                    pixels[(py * w + px) as usize] = colour;
                }
            }
        }
    }

    /// Text anchored at pixel (x, y): `anchor` is the fraction of the text's width and
    /// height left of and above the anchor point ([0, 0] top-left, [0.5, 0.5] centred).
    pub fn text(&mut self, s: &str, x: f32, y: f32, scale: u32, c: Rgb, anchor: [f32; 2]) {
        let w = text_width(s, scale) as f32;
        let h = (GLYPH * scale) as f32;
        let (x0, y0) = ((x - anchor[0] * w).round(), (y - anchor[1] * h).round());
        draw_text(&mut self.pixmap, s, x0 as i32, y0 as i32, scale, c);
    }

    pub fn legend(&mut self, key: LegendKey, label: impl Into<String>) {
        self.legend.push((key, label.into()));
    }

    /// Clears the margins (clipping what strayed outside the axes box), then draws the axes
    /// box, ticks every [`tick_step`] units with labels, the axis names, title and legend.
    pub fn finish(mut self) -> image::RgbaImage {
        let (w, h) = (self.layout.width as f32, self.layout.height as f32);
        let [l, t, r, b] = self.view.rect.map(|v| v as f32);
        let white = paint(BACKGROUND, 1.0);
        for rect in [
            Rect::from_ltrb(0.0, 0.0, w, t),
            Rect::from_ltrb(0.0, b, w, h),
            Rect::from_ltrb(0.0, t, l, b),
            Rect::from_ltrb(r, t, w, b),
        ]
        .into_iter()
        .flatten()
        {
            self.pixmap
                .fill_rect(rect, &white, Transform::identity(), None);
        }
        // Axes box just outside the plotted pixels, on pixel centres so it stays crisp.
        let frame = px_path(
            [
                [l - 0.5, t - 0.5],
                [r + 0.5, t - 0.5],
                [r + 0.5, b + 0.5],
                [l - 0.5, b + 0.5],
            ],
            true,
        );
        self.stroke_px(frame, AXIS, 1.0, 1.0);

        let v = self.view;
        let step = tick_step((v.x[1] - v.x[0]).max(v.y[1] - v.y[0]));
        let (ts, ls) = (self.layout.tick_scale, self.layout.label_scale);
        let tick_len = 5.0;
        let mut ticks_path = PathBuilder::new();
        for x in ticks(v.x, step) {
            let px = v.to_px([x, 0.0])[0].floor() + 0.5;
            ticks_path.move_to(px, b + 0.5);
            ticks_path.line_to(px, b + 0.5 + tick_len);
            let label = tick_label(x, step);
            self.text(&label, px, b + tick_len + 4.0, ts, TEXT, [0.5, 0.0]);
        }
        let mut widest = 0;
        for y in ticks(v.y, step) {
            let py = v.to_px([0.0, y])[1].floor() + 0.5;
            ticks_path.move_to(l - 0.5, py);
            ticks_path.line_to(l - 0.5 - tick_len, py);
            let label = tick_label(y, step);
            widest = widest.max(text_width(&label, ts));
            self.text(&label, l - tick_len - 4.0, py, ts, TEXT, [1.0, 0.5]);
        }
        self.stroke_px(ticks_path.finish(), AXIS, 1.0, 1.0);

        let below_ticks = b + tick_len + 4.0 + (GLYPH * ts) as f32 + 6.0;
        let [h, v] = self.axes;
        self.text(h, (l + r) / 2.0, below_ticks, ls, TEXT, [0.5, 0.0]);
        let left_of_ticks = l - tick_len - 4.0 - widest as f32 - 8.0;
        self.text(v, left_of_ticks, (t + b) / 2.0, ls, TEXT, [1.0, 0.5]);
        let title = std::mem::take(&mut self.title);
        let tscale = self.layout.title_scale;
        self.text(&title, (l + r) / 2.0, t / 2.0, tscale, TEXT, [0.5, 0.5]);
        self.draw_legend();

        let data = self
            .pixmap
            .pixels()
            .iter()
            .flat_map(|p| {
                let c = p.demultiply();
                [c.red(), c.green(), c.blue(), c.alpha()]
            })
            .collect();
        image::RgbaImage::from_raw(self.layout.width, self.layout.height, data)
            .expect("the buffer holds width x height pixels")
    }

    fn draw_legend(&mut self) {
        if self.legend.is_empty() {
            return;
        }
        let entries = std::mem::take(&mut self.legend);
        let [_, t, r, _] = self.view.rect.map(|v| v as f32);
        let (x0, x1) = (r + 16.0, self.layout.width as f32 - 8.0);
        let max_chars = ((x1 - x0 - 44.0) / GLYPH as f32).max(1.0) as usize;
        let wrapped: Vec<Vec<String>> = entries
            .iter()
            .map(|(_, label)| wrap(label, max_chars))
            .collect();
        let line_h = GLYPH as f32 + 3.0;
        let row_h = |lines: usize| (lines as f32 * line_h + 9.0).max(20.0);
        let y1 = t + 6.0 + wrapped.iter().map(|l| row_h(l.len())).sum::<f32>();
        let boxed = px_path([[x0, t], [x1, t], [x1, y1], [x0, y1]], true);
        self.stroke_px(boxed, LEGEND_EDGE, 1.0, 1.0);
        let mut y = t + 3.0;
        for ((key, _), lines) in entries.iter().zip(&wrapped) {
            let h = row_h(lines.len());
            let (cx, cy) = (x0 + 19.0, y + h / 2.0);
            let square = |half: f32| {
                [
                    [cx - half, cy - half],
                    [cx + half, cy - half],
                    [cx + half, cy + half],
                    [cx - half, cy + half],
                ]
            };
            match *key {
                LegendKey::Marker(m, c) => {
                    let width = if m == Marker::Cross { 2.5 } else { 1.8 };
                    self.stroke_px(marker_path(m, [cx, cy], 5.0), c, 1.0, width);
                }
                LegendKey::Line(c, width, alpha) => {
                    let line = px_path([[cx - 11.0, cy], [cx + 11.0, cy]], false);
                    self.stroke_px(line, c, alpha, width);
                }
                LegendKey::Patch(c) => {
                    self.fill_px(px_path(square(6.5), true), c, 1.0);
                    self.stroke_px(px_path(square(6.5), true), LEGEND_EDGE, 1.0, 1.0);
                }
                LegendKey::Dot(c) => self.fill_px(px_path(square(3.0), true), c, 1.0),
            }
            let top = cy - lines.len() as f32 * line_h / 2.0 + 1.5;
            for (k, line) in lines.iter().enumerate() {
                self.text(
                    line,
                    x0 + 36.0,
                    top + k as f32 * line_h,
                    1,
                    TEXT,
                    [0.0, 0.0],
                );
            }
            y += h;
        }
    }
}

/// Splits `s` at spaces into lines of at most `max` characters (longer words are cut).
fn wrap(s: &str, max: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in s.split_whitespace() {
        let mut word: Vec<char> = word.chars().collect();
        while word.len() > max {
            if !cur.is_empty() {
                lines.push(std::mem::take(&mut cur));
            }
            lines.push(word.drain(..max).collect());
        }
        let word: String = word.into_iter().collect();
        let fits = cur.is_empty() || cur.chars().count() + 1 + word.chars().count() <= max;
        if !fits {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(&word);
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_steps_are_round() {
        assert_eq!(tick_step(190.0), 20.0);
        assert_eq!(tick_step(100.0), 10.0);
        assert_eq!(tick_step(30.0), 5.0);
        assert_eq!(tick_step(1.5), 0.2);
        assert_eq!(
            ticks([-95.4, 95.4], 20.0),
            [-80.0, -60.0, -40.0, -20.0, 0.0, 20.0, 40.0, 60.0, 80.0]
        );
        assert_eq!(tick_label(-0.0, 20.0), "0");
        assert_eq!(tick_label(0.4, 0.2), "0.4");
    }

    #[test]
    fn legend_labels_wrap_at_spaces() {
        assert_eq!(
            wrap("survived smoothing (1234)", 20),
            ["survived smoothing", "(1234)"]
        );
        assert_eq!(wrap("abcdef", 4), ["abcd", "ef"]);
        assert_eq!(wrap("", 4), [""]);
    }

    #[test]
    fn view_keeps_equal_aspect_and_covers_the_request() {
        let v = View::fit(&AREA_LAYOUT, [-95.0, 95.0], [15.0, 125.0]);
        let [l, t, r, b] = v.rect;
        assert!(((r - l) / (v.x[1] - v.x[0]) - (b - t) / (v.y[1] - v.y[0])).abs() < 1e-9);
        assert!(v.x[0] <= -95.0 && v.x[1] >= 95.0 && v.y[0] <= 15.0 && v.y[1] >= 125.0);
        // Corners of the shown range land on the corners of the axes box; y points up.
        let [x, y] = v.to_px([v.x[0], v.y[1]]);
        assert!((x as f64 - l).abs() < 1e-3 && (y as f64 - t).abs() < 1e-3);
        let [x, y] = v.to_px([v.x[1], v.y[0]]);
        assert!((x as f64 - r).abs() < 1e-3 && (y as f64 - b).abs() < 1e-3);
    }
}
