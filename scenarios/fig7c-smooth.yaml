# Fig. 7(c): drastic parameter changes, all at once, with the NA-CPG alone: the outputs stay smooth.
name: fig7c-smooth
stop_time: 12.0
components:
  cpg:
    fmu: NACPG
    start: {omega: 1 Hz, A_1: 10 deg, A_2: 10 deg, A_3: 10 deg, A_4: 10 deg,
            dphi_1: 30 deg, dphi_2: 30 deg, dphi_3: 30 deg}
events:
  - {at: 4.0, set: {cpg.A_1: 40 deg, cpg.A_2: 40 deg, cpg.A_3: 40 deg, cpg.A_4: 40 deg,
                    cpg.omega: 2 Hz}}
  - {at: 8.0, set: {cpg.A_1: 5 deg, cpg.A_2: 5 deg, cpg.A_3: 5 deg, cpg.A_4: 5 deg,
                    cpg.omega: 0.5 Hz}}
