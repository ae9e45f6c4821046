"""Grey-box identification of the rig (thesis sec. 2.6), and a virtual lab to try it on.

- :mod:`uavrig.identify.data`: the data format (CSV + experiment YAML) and its checks;
- :mod:`uavrig.identify.lab`: the built-in experiments on the MuJoCo plant with joints locked;
- :mod:`uavrig.identify.simulate`: the analytic model with joints locked, with sensitivities;
- :mod:`uavrig.identify.fit`: the output-error fit with standard errors, intervals, correlations;
- :mod:`uavrig.identify.closed_forms`: the thesis's quick methods (decay fit, force balance, quadratic).

Heavy modules (MuJoCo, CasADi) load only when the submodule that needs them is imported.
"""
