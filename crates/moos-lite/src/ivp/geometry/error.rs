//! Why a seglist (pattern) or polygon string was refused.

/// The longest spec read, in bytes. A longer one is refused before it is looked at.
pub const MAX_SPEC_BYTES: usize = 64 * 1024;

/// The most vertices a seglist or polygon may have. A pattern that would have more (a lawnmower
/// with a tiny lane width, a zigzag of a million periods) is refused before it is built.
pub const MAX_VERTICES: usize = 10_000;

/// Why [`string_to_seglist`](super::string_to_seglist) or
/// [`string_to_polygon`](super::string_to_polygon) refused a spec.
///
/// Most variants are refusals MOOS-IvP makes too (its readers return an empty object). The bounds
/// (`TooLong`, `TooManyVertices`), `Overflow`, `Nul` and `Unsupported` are our own: they refuse
/// input that MOOS-IvP would turn into garbage, loop on, or that this reader does not model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatternError {
    #[error("the spec is empty")]
    Empty,
    #[error("the spec is {len} bytes, beyond the limit of {max}")]
    TooLong { len: usize, max: usize },
    #[error("the spec holds a NUL character")]
    Nul,
    #[error("more than {max} vertices")]
    TooManyVertices { max: usize },
    /// A number beyond what a double holds (a 400-digit integer, `inf`, `nan`), or arithmetic
    /// on the spec's numbers that overflows (a vertex at infinity, a coordinate too large to
    /// snap: more than 2^63 steps).
    #[error("{0}: a number too large to compute with")]
    Overflow(String),
    /// A malformed `pts={...}` block.
    #[error("bad pts={{...}}: {0}")]
    BadPoints(String),
    #[error("{format}: `{value}` is not a number (for {key})")]
    NotANumber {
        format: &'static str,
        key: String,
        value: String,
    },
    #[error("{format}: missing `{key}=`")]
    Missing {
        format: &'static str,
        key: &'static str,
    },
    #[error("{format}: {reason}")]
    Invalid {
        format: &'static str,
        reason: String,
    },
    #[error("{format}: `{key}` is not one of its keys")]
    UnknownKey { format: &'static str, key: String },
    #[error("not a convex polygon: {0}")]
    NotConvex(String),
    #[error("the polygon format `{0}` is not supported (only pts={{...}}, x,y:x,y and radial)")]
    Unsupported(String),
    /// A polygon spec with `active=false` and no usable points: MOOS-IvP reads it as a request to
    /// erase the drawing with that label, not as a polygon.
    #[error("an inactive polygon without points (erases the drawing labelled {label:?})")]
    Inactive { label: Option<String> },
}

impl PatternError {
    /// A refusal that ends the reading at once: no other reader is tried.
    pub(super) fn is_final(&self) -> bool {
        matches!(
            self,
            PatternError::TooLong { .. }
                | PatternError::Nul
                | PatternError::TooManyVertices { .. }
                | PatternError::Overflow(_)
                | PatternError::Unsupported(_)
        )
    }
}
