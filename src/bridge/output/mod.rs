//! What a study hands back and how it is written: the summary and history (`report`) and the
//! result folder (`files`).

pub mod files;
pub mod report;
