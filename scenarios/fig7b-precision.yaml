# Fig. 7(b): amplitude precision at alpha = 30 (the default). `--set cpg.scheme=paper` runs the
# paper's own scheme (eqs. 2-5 as printed), whose amplitude overshoots by about 5 %.
name: fig7b-precision
stop_time: 10.0
components:
  cpg:
    fmu: NACPG
    start: {alpha: 30, omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg,
            dphi_1: 30 deg, dphi_2: 15 deg, dphi_3: 15 deg}
