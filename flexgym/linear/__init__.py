"""The paper's linear model (Section III) for any :class:`flexgym.coupling.Aircraft`: the exact
linearized lattice map, the monolithic discrete-time system (Eq. 12-13) and its stability, and
Eq. 14 flight (modal structure, linear or reduced UVLM, nonlinear rigid body), single and
batched. It builds on the nonlinear engine (:mod:`flexgym.aeroelastic`: trim, coupled flight's
outputs and input checks), which never imports it (docs/architecture.md)."""
