"""MOOS-IvP configuration blocks that the comparison scripts share (compare-helm.py,
compare-survey.py, footprint-stack.py): pMarinePIDV22 with s4_delta's gains, and
BHV_AvoidObstacleV24 as MOOS-IvP's m34_bo_alpha sets it. Python 3 standard library only."""


def marine_pid_block(yaw_kp=0.5, verbose=False, comment=""):
    """`ProcessConfig = pMarinePIDV22` with depth control and s4_delta's gains, but for
    `yaw_kp` (s4_delta's is 0.5), with `comment` lines (each starting `//`) before the gains."""
    lines = ["ProcessConfig = pMarinePIDV22", "{", "  AppTick    = 20", "  CommsTick  = 20"]
    if verbose:
        lines.append("  verbose       = true")
    lines.append("  depth_control = true")
    lines += [f"  {c}" for c in comment.splitlines()]
    lines += [
        f"  yaw_pid_kp             = {yaw_kp:g}",
        "  yaw_pid_kd             = 0.0",
        "  yaw_pid_ki             = 0.0",
        "  yaw_pid_integral_limit = 0.07",
        "  speed_pid_kp             = 1.0",
        "  speed_pid_kd             = 0.0",
        "  speed_pid_ki             = 0.0",
        "  speed_pid_integral_limit = 0.07",
        "  pitch_pid_kp             = 1.5",
        "  pitch_pid_kd             = 1.0",
        "  pitch_pid_ki             = 0",
        "  pitch_pid_integral_limit = 0",
        "  z_to_pitch_pid_kp             = 0.12",
        "  z_to_pitch_pid_kd             = 0",
        "  z_to_pitch_pid_ki             = 0.004",
        "  z_to_pitch_pid_integral_limit = 0.05",
        "  maxrudder    = 100",
        "  maxthrust    = 100",
        "  maxpitch     = 15",
        "  maxelevator  = 13",
        "  speed_factor = 20",
        "}",
    ]
    return "\n".join(lines)


def avoid_obstacle_block(pwt_outer_dist=15):
    """`Behavior = BHV_AvoidObstacleV24` spawned by pObstacleMgr's OBSTACLE_ALERT, with
    m34_bo_alpha's settings (its outer distance 15 m) but for `pwt_outer_dist`."""
    return f"""Behavior = BHV_AvoidObstacleV24
{{
  name       = avd_ob_
  pwt        = 500
  condition  = DEPLOY = true
  templating = spawn
  updates    = OBSTACLE_ALERT
  use_refinery      = true
  allowable_ttc     = 5
  min_util_cpa_dist = 3
  max_util_cpa_dist = 7
  pwt_outer_dist    = {pwt_outer_dist:g}
  pwt_inner_dist    = 5
  completed_dist    = 15
}}"""
