//! Requirements on a detector's figures, as `swarmcam score --require` takes them:
//! `recall>=0.8`, `recall[blur_px<2]>=0.95`, `corner_rmse_px<=0.5`,
//! `recall[lighting=midday-sun,distance_m<1]>=0.5`.

use super::{summary, FrameMatch, Positives, Quantity, Summary, TagOutcome};
use crate::error::{Error, Result};

/// A comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmp {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `=` or `==`
    Eq,
    /// `!=`
    Ne,
}

impl Cmp {
    /// Its text, as parsed.
    pub fn text(self) -> &'static str {
        match self {
            Cmp::Lt => "<",
            Cmp::Le => "<=",
            Cmp::Gt => ">",
            Cmp::Ge => ">=",
            Cmp::Eq => "==",
            Cmp::Ne => "!=",
        }
    }

    /// Whether `a` compares so with `b`.
    pub fn holds<T: PartialOrd>(self, a: T, b: T) -> bool {
        match self {
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
            Cmp::Gt => a > b,
            Cmp::Ge => a >= b,
            Cmp::Eq => a == b,
            Cmp::Ne => a != b,
        }
    }

    /// The comparison at the start of `s` and the rest.
    fn split(s: &str) -> Option<(Cmp, &str)> {
        [
            ("<=", Cmp::Le),
            (">=", Cmp::Ge),
            ("==", Cmp::Eq),
            ("!=", Cmp::Ne),
            ("<", Cmp::Lt),
            (">", Cmp::Gt),
            ("=", Cmp::Eq),
        ]
        .into_iter()
        .find_map(|(t, c)| s.strip_prefix(t).map(|rest| (c, rest)))
    }
}

/// A figure a requirement bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// Found over labelled.
    Recall,
    /// False detections a frame.
    FalsePerFrame,
    /// Detections with the wrong id, in all.
    WrongIds,
    /// Second detections of a found tag, in all.
    Duplicates,
    /// Corner error, root mean square, pixels.
    CornerRmsePx,
    /// Corner error, 95th percentile, pixels.
    CornerP95Px,
    /// Pose translation error, mean, metres.
    TranslationErrorM,
    /// Pose rotation error, mean, degrees.
    RotationErrorDeg,
}

impl Metric {
    /// Every metric.
    pub const ALL: [Metric; 8] = [
        Metric::Recall,
        Metric::FalsePerFrame,
        Metric::WrongIds,
        Metric::Duplicates,
        Metric::CornerRmsePx,
        Metric::CornerP95Px,
        Metric::TranslationErrorM,
        Metric::RotationErrorDeg,
    ];

    /// Its name in requirements and in the summary's JSON.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Recall => "recall",
            Metric::FalsePerFrame => "false_per_frame",
            Metric::WrongIds => "wrong_ids",
            Metric::Duplicates => "duplicates",
            Metric::CornerRmsePx => "corner_rmse_px",
            Metric::CornerP95Px => "corner_p95_px",
            Metric::TranslationErrorM => "translation_error_m",
            Metric::RotationErrorDeg => "rotation_error_deg",
        }
    }

    /// Whether it counts detections rather than tags (and so takes no tag filter).
    fn counts_detections(self) -> bool {
        matches!(
            self,
            Metric::FalsePerFrame | Metric::WrongIds | Metric::Duplicates
        )
    }

    /// Its value in a summary (`None` where there is nothing to measure it on).
    pub fn of(self, s: &Summary) -> Option<f64> {
        match self {
            Metric::Recall => s.recall,
            Metric::FalsePerFrame => Some(s.false_per_frame),
            Metric::WrongIds => Some(s.wrong_ids as f64),
            Metric::Duplicates => Some(s.duplicates as f64),
            Metric::CornerRmsePx => s.corner_rmse_px,
            Metric::CornerP95Px => s.corner_p95_px,
            Metric::TranslationErrorM => s.translation_error_m.map(|e| e.mean),
            Metric::RotationErrorDeg => s.rotation_error_deg.map(|e| e.mean),
        }
    }
}

/// What a filter compares a quantity with.
#[derive(Clone, Debug, PartialEq)]
pub enum FilterValue {
    /// A number.
    Number(f64),
    /// A name (the lighting).
    Name(String),
}

/// One condition on the tags a requirement scores.
#[derive(Clone, Debug, PartialEq)]
pub struct Filter {
    /// The quantity.
    pub quantity: Quantity,
    /// How it compares.
    pub cmp: Cmp,
    /// With what.
    pub value: FilterValue,
}

impl Filter {
    /// Whether `t` passes.
    pub fn keeps(&self, t: &TagOutcome) -> bool {
        match &self.value {
            FilterValue::Name(n) => {
                let have = t.context.lighting.as_deref().unwrap_or("unknown");
                self.cmp.holds(have, n.as_str())
            }
            FilterValue::Number(v) => t
                .number(self.quantity)
                .is_some_and(|x| self.cmp.holds(x, *v)),
        }
    }
}

/// A requirement: a metric over the tags its filters keep, compared with a bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Requirement {
    /// As the user wrote it.
    pub text: String,
    /// The figure.
    pub metric: Metric,
    /// The conditions on the tags, all of which must hold.
    pub filters: Vec<Filter>,
    /// How the figure must compare with the bound.
    pub cmp: Cmp,
    /// The bound.
    pub bound: f64,
}

/// The name at the start of `s` (after blanks: letters, digits, `_`) and the rest.
fn split_name(s: &str) -> (&str, &str) {
    let s = s.trim_start();
    let end = s
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    s.split_at(end)
}

/// The error of a requirement that does not parse.
fn bad(text: &str, what: impl std::fmt::Display) -> Error {
    Error::Flag {
        flag: "--require",
        value: crate::error::shown(text),
        message: format!(
            "{} (write METRIC[QUANTITY<VALUE,...]>=BOUND, such as recall[blur_px<2]>=0.95)",
            crate::error::shown(&what.to_string())
        ),
    }
}

impl Requirement {
    /// Parses `METRIC[FILTER,...]CMP BOUND`.
    pub fn parse(text: &str) -> Result<Self> {
        let (name, rest) = split_name(text);
        let metric = Metric::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Metric::ALL.iter().map(|m| m.name()).collect();
                bad(
                    text,
                    format!("unknown metric `{name}`: use {}", names.join(", ")),
                )
            })?;
        let (filters, rest) = match rest.trim_start().strip_prefix('[') {
            Some(inner) => {
                let close = inner
                    .find(']')
                    .ok_or_else(|| bad(text, "a `[` without its `]`"))?;
                let filters = inner[..close]
                    .split(',')
                    .map(|f| Self::filter(text, f))
                    .collect::<Result<Vec<_>>>()?;
                (filters, &inner[close + 1..])
            }
            None => (Vec::new(), rest),
        };
        if metric.counts_detections() && !filters.is_empty() {
            return Err(bad(
                text,
                format!(
                    "{} counts detections, not tags: it takes no [filter]",
                    metric.name()
                ),
            ));
        }
        let (cmp, bound) = Cmp::split(rest.trim_start())
            .ok_or_else(|| bad(text, "no comparison (<, <=, >, >=, ==, !=)"))?;
        let bound = bound.trim();
        let bound: f64 = bound
            .parse()
            .ok()
            .filter(|b: &f64| b.is_finite())
            .ok_or_else(|| bad(text, format!("the bound `{bound}` is not a finite number")))?;
        Ok(Requirement {
            text: text.trim().to_string(),
            metric,
            filters,
            cmp,
            bound,
        })
    }

    /// Parses one `QUANTITY CMP VALUE` of a filter.
    fn filter(text: &str, f: &str) -> Result<Filter> {
        let (name, rest) = split_name(f);
        let quantity = Quantity::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = Quantity::ALL.iter().map(|q| q.name()).collect();
            bad(
                text,
                format!("unknown quantity `{name}`: use {}", names.join(", ")),
            )
        })?;
        let (cmp, value) = Cmp::split(rest.trim_start())
            .ok_or_else(|| bad(text, format!("`{}` has no comparison", f.trim())))?;
        let value = value.trim();
        let value = if quantity.is_named() {
            if !matches!(cmp, Cmp::Eq | Cmp::Ne) {
                return Err(bad(
                    text,
                    format!("{name} is a name: compare it with == or !="),
                ));
            }
            FilterValue::Name(value.to_string())
        } else {
            FilterValue::Number(
                value
                    .parse()
                    .ok()
                    .filter(|v: &f64| !v.is_nan())
                    .ok_or_else(|| bad(text, format!("`{value}` is not a number")))?,
            )
        };
        Ok(Filter {
            quantity,
            cmp,
            value,
        })
    }

    /// The figure over `tags` and `frames`, or `None` where nothing is left to measure it on.
    pub fn measure(
        &self,
        tags: &[TagOutcome],
        frames: &[FrameMatch],
        positives: &Positives,
    ) -> Option<f64> {
        let relaxed: Vec<Quantity> = self.filters.iter().map(|f| f.quantity).collect();
        let s = summary(tags, frames, positives, &relaxed, |t| {
            self.filters.iter().all(|f| f.keeps(t))
        });
        self.metric.of(&s)
    }

    /// Whether `value` meets the requirement (an unmeasured figure never does).
    pub fn met_by(&self, value: Option<f64>) -> bool {
        value.is_some_and(|v| self.cmp.holds(v, self.bound))
    }
}
