"""Controllers and event triggers, one module per block of the paper's Fig. 2.

    trajectory p_h ──> guidance.py ──> los.py ──> performance.py ──> transform.py
    (reference.py)     (target point)  (10)-(16)   (23) + judgment    (24)
                                                                          │
    plant <── saturation (6) <── triggers.py <── hinf.py <── dsc_filter.py <── virtual_control.py
              (the loop's)       (48)-(51)       (43)-(47)    (38)-(40)          (36), k(x): predefined_time.py

``paper.py`` wires the blocks into the paper's controller; ``base.py`` holds
the interfaces every controller and trigger implements.  Installed as
``auv_mujoco.controllers``.
"""
