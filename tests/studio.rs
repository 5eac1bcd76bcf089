//! Studio build tests (placeholder).
#![cfg(all(feature = "oiio", feature = "ocio"))]
