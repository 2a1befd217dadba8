"""
The paper's layer: its tasks and methods (``registry``; ``methods`` trains them), how each primitive is trained
(``recipes``), RL Zoo glue (``zoo``, ``zoo_headless``, ``hpo``, ``ray_sweep``), the composed tasks
(``composed_env``), shipping (``ship``, ``ship_meta``, ``shipped_meta``, ``evaluate_meta``), Table 1 (``table``),
the diagnostics and the command line (``cli``). The library (the other sub-packages) never imports this one.
"""
