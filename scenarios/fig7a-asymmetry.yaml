# Fig. 7(a): the NA-CPG alone, h_a = 0.4 on every joint: asymmetric half-cycles, same period.
name: fig7a-asymmetry
stop_time: 10.0
components:
  cpg:
    fmu: NACPG
    start: {omega: 1 Hz, A_1: 20 deg, A_2: 20 deg, A_3: 20 deg, A_4: 20 deg,
            h_a_1: 0.4, h_a_2: 0.4, h_a_3: 0.4, h_a_4: 0.4,
            dphi_1: 30 deg, dphi_2: 30 deg, dphi_3: 30 deg}
