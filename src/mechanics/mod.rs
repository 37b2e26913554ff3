//! Membrane mechanics (DESIGN.md section 6): surface force laws that map a deformed mesh, its reference state
//! and parameters to nodal forces and a traction jump `Delta f`.
//!
//! Sign convention (DESIGN.md section 3): a law returns the nodal force `F_i` that the membrane exerts on the
//! fluid at vertex `i` (for an energy `W`, `F_i = -dW/dx_i`), and the traction jump is
//! `Delta f_i = -F_i / A_i` with `A_i` the Meyer mixed area of vertex `i`.
