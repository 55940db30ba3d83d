//! The sheet crate's error type: every failure names what to fix (the template file and line,
//! the step, the recorded weighing).

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SheetError {
    #[error("the plan has no steps: nothing to print (make a plan with `tintlab plan RECIPES --out PLAN.json` first)")]
    EmptyPlan,
    #[error("{file}:{line}: unknown field `{field}` in {section}; known fields: {known}")]
    UnknownField {
        file: String,
        line: usize,
        section: String,
        field: String,
        known: String,
    },
    #[error("{file}:{line}: {message}")]
    Template {
        file: String,
        line: usize,
        message: String,
    },
    #[error("cannot read template {path}: {source}")]
    TemplateIo {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("unknown paper size `{0}`: use `a4` or `letter`")]
    UnknownPaper(String),
    #[error("{0}")]
    Layout(String),
    #[error("recorded weighing {index}: {message}")]
    Record { index: usize, message: String },
    #[error("cannot parse the recorded weighings: {0} (expected a JSON list of {{\"step\", \"input\", \"actual_g\", \"time\", \"operator\"}})")]
    RecordJson(#[from] serde_json::Error),
    #[error("cannot load the embedded font: {0}")]
    Font(String),
    #[error("cannot predict the parts' appearance: {0}")]
    Prediction(String),
    #[error("cannot encode QR code for `{0}`")]
    Qr(String),
}

pub type Result<T> = std::result::Result<T, SheetError>;
