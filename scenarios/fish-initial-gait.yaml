# The fish at the paper's initial gait (section 4.2): A [10, 15, 20, 25] deg, dphi [30, 15, 15]
# deg at 1 Hz. The fish model's reference figures: 0.30 m/s along the mean path, a lateral head
# swing of 0.127 m/s peak to peak (the fish model's specification, components/fish_fmu/README.md).
name: fish-initial-gait
stop_time: 20.0
components:
  cpg:
    fmu: NACPG
    start: {omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg,
            dphi_1: 30 deg, dphi_2: 15 deg, dphi_3: 15 deg}
  fish:
    fmu: RoboticFish
connections:
  - cpg.theta_1 -> fish.theta_cmd_1
  - cpg.theta_2 -> fish.theta_cmd_2
  - cpg.theta_3 -> fish.theta_cmd_3
  - cpg.theta_4 -> fish.theta_cmd_4
outputs: [cpg.theta_1, cpg.theta_2, cpg.theta_3, cpg.theta_4, fish.x, fish.y, fish.psi, fish.vx,
          fish.vy, fish.u, fish.v, fish.power]
