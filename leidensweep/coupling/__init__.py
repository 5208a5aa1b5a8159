"""Film-solid coupling: the film's load on the sphere's deformed surface, the compliances
(the gap as a function of the pressure), and the steady coupled solves of the linear and the
neo-Hookean sphere.  This layer knows both the film (lambda, Hertzian units) and the solid
(units of R and E)."""
