//! REPRODUCTION.md and `helfand fit`'s text: the verdicts and their numbers ([`verdict`]) and
//! the text around them ([`markdown`]).

pub mod markdown;
pub mod verdict;

pub use markdown::{fit_text, fits_text, reproduction_markdown};
pub use verdict::{judge, pm, verdicts, Verdict, AGREEMENT_SE};
