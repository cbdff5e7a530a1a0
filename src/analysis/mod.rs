//! Theory fits of MODEL.md M10 (paper Eqs. 3 and 4).

pub mod fit;
