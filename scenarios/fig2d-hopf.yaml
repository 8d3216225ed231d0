# Fig. 2(d): the original Hopf CPG under a drastic change of amplitude and frequency diverges;
# the FMU refuses the step once its state is no longer finite, so the run ends with status 1.
# fig2d-nacpg.yaml runs the same schedule on the NA-CPG.
name: fig2d-hopf
stop_time: 10.0
components:
  cpg:
    fmu: HopfCPG
    start: {omega: 1 Hz, A_1: 10 deg, A_2: 10 deg, A_3: 10 deg, A_4: 10 deg,
            dphi_1: 30 deg, dphi_2: 30 deg, dphi_3: 30 deg}
events:
  - {at: 3.0, set: {cpg.A_1: 150 deg, cpg.A_2: 150 deg, cpg.A_3: 150 deg, cpg.A_4: 150 deg,
                    cpg.omega: 3 Hz}}
  - {at: 6.0, set: {cpg.A_1: 5 deg, cpg.A_2: 5 deg, cpg.A_3: 5 deg, cpg.A_4: 5 deg,
                    cpg.omega: 0.5 Hz}}
