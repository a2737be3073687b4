//! The finite-element toolkit, in the order a solve uses it: a structured grid of tagged
//! blocks (`mesh`: rectangles or bricks), shape functions and per-element values computed
//! once (`element`, generic in the dimension), the
//! DOF map and the sparse pattern with its scatter table built once (`assembly`), the
//! hyperelastic body that assembles residual and exact tangent (`solid` in plane stress,
//! `solid3d` on hexahedra with a 3-D law), the sparse
//! factorisation refactored per iteration (`linear`), Newton with a line search
//! (`newton`) and adaptive stepping with cut-back (`stepping`). `heat` is transient
//! conduction on the same grid; `reissner` the geometrically exact beam, the cheap model
//! level of slender LCE cantilevers. Nothing here knows scenes, datasets or studies.

pub mod assembly;
pub mod element;
pub mod heat;
pub mod linear;
pub mod mesh;
pub mod newton;
pub mod reissner;
pub mod solid;
pub mod solid3d;
pub mod stepping;
