"""The nonlinear aeroelastic engine (the paper's Section II) for any
:class:`flexgym.coupling.Aircraft`: static aeroelasticity, trim, coupled flight and its
interface quasi-Newton. The linear model of Section III is :mod:`flexgym.linear`, the fidelity
factory :mod:`flexgym.fidelity` (docs/architecture.md)."""
