//! The one integration-test binary. Table of contents:
//! - `robot`: DH file and URDF against the paper's DH matrices; every file in `robots/` loads.

mod robot;
