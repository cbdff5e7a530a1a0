//! Theory fits of docs/model.md M10 (paper Eqs. 3 and 4).

pub mod fit;
