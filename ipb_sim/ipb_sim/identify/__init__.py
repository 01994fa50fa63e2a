"""``ipb identify motor``: a designed excitation through the DAQ, and the fit of the actuator.

:mod:`.experiment` designs the steps and plays them inside the soft limits,
:mod:`.steps` turns a session or a bag into a recording and its step table,
:mod:`.fit` fits the identifiable combinations with the diagnoser's
multiple-shooting LM (:mod:`ipb_sim.diagnose.shooting`), :mod:`.split` turns
them into motor constants with the extra measurements that separate them,
:mod:`.compare` scores the models on held-out steps (thesis table 3.7),
:mod:`.report` writes identified.yaml, identification.json and index.html.
"""
