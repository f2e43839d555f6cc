//! placeholder (helper delivers)
#![allow(missing_docs, unused)]
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    #[error("x")]
    InvalidParameter { name: &'static str, reason: String },
}
