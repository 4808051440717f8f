//! Small deterministic SVG charts for reports, written by hand: a line chart with several series and a legend
//! ([`LineChart`]), means with 95 % intervals with the series shifted apart ([`IntervalChart`]), a grouped bar
//! chart ([`BarChart`]) and a per-target coverage timeline ([`Timeline`]: one row per target, the spans where
//! it was tracked, one colour per identity or hypothesis); [`active`] holds the tables and plots of
//! `argus experiment active`, [`metrics`] the tables, JSON and bars of tracking metrics (`argus eval mot`),
//! [`scene`] the reports of tracklets and trajectories against a scene's truth.
//!
//! Every chart is a plain value; `render()` returns the SVG document as a `String` (nothing here writes a
//! file, the commands do). The output depends on the value only: coordinates are printed with two decimals,
//! axis ticks at 1, 2 or 5 × 10^k with as many decimals as the step needs, colours come from a fixed
//! palette in the order keys first appear, and no font is embedded or measured (text uses the generic
//! `sans-serif` family, and widths are estimated from character counts). Text is XML-escaped. Non-finite
//! values are not drawn: a line breaks there, a bar is left out and its tooltip says `n/a`.
//!
//! ```
//! use argus::report::{LineChart, Series};
//! let chart = LineChart {
//!     title: "Recall over time".into(),
//!     x_label: "time (s)".into(),
//!     y_label: "recall".into(),
//!     series: vec![Series { name: "cam_1".into(), points: vec![(0.0, 0.5), (10.0, 0.75)] }],
//!     y_range: Some((0.0, 1.0)),
//! };
//! let svg = chart.render();
//! assert!(svg.starts_with("<svg") && svg.contains("cam_1"));
//! ```

pub mod active;
mod axis;
mod bar;
pub mod html;
mod interval;
mod line;
pub mod metrics;
pub mod scene;
mod svg;
mod timeline;

pub use axis::{format_tick, nice_ticks};
pub use bar::{BarChart, BarSeries};
pub use interval::{IntervalChart, IntervalPoint, IntervalSeries};
pub use line::{LineChart, Series};
pub use svg::{colour, escape, PALETTE};
pub use timeline::{Span, Timeline, TimelineRow};
