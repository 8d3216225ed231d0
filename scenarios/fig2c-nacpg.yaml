# Fig. 2(c), the NA-CPG side: the schedule of fig2c-hopf.yaml; the outputs stay bounded and smooth.
name: fig2c-nacpg
stop_time: 10.0
components:
  cpg:
    fmu: NACPG
    start: {omega: 1 Hz, A_1: 10 deg, A_2: 10 deg, A_3: 10 deg, A_4: 10 deg,
            dphi_1: 30 deg, dphi_2: 30 deg, dphi_3: 30 deg}
events:
  - {at: 3.0, set: {cpg.A_1: 120 deg, cpg.A_2: 120 deg, cpg.A_3: 120 deg, cpg.A_4: 120 deg,
                    cpg.omega: 3 Hz}}
  - {at: 6.0, set: {cpg.A_1: 5 deg, cpg.A_2: 5 deg, cpg.A_3: 5 deg, cpg.A_4: 5 deg,
                    cpg.omega: 0.5 Hz}}
