//! The boundary integral system of eq. (3.5) of the seed: quadrature, layer potentials, operator backends, GMRES.
