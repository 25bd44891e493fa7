# The robot's four interaction functions (paper Sec. 2.1.2, Table 1) and the parameters of
# both partner methods. Keys left out take these same values (probdet.partner.model.SensorModel()
# equals this file; a test keeps them equal). Angles in degrees here, radians in the code.
format: probdet-sensors/1

functions:
  tactile:                      # touch sensors on the head and body: touch is always intimate
    range_m: 0.5                # an arm's length (Sec. 2.1.2 (1))
    sensor_bearings_deg: [-180, -135, -90, -45, 0, 45, 90, 135]   # eight sensors around the body
    bearing_sigma_deg: 20.0     # a touched sensor's direction against the toucher's bearing
    adjacent_touch_prob: 0.15   # the hand lands on the neighbouring sensor
    detection_prob: 0.95        # a touch is registered
    stimulus_error_prob: 0.05   # a pat read as a hit or the reverse
    false_alarm_hz: 0.003
  speech:                       # isolated-word recognition: no direction, no range
    range_m: 1.5                # > 85 % of words recognised closer than 1.5 m (Sec. 2.1.2 (2))
    detection_prob: 0.85        # per utterance
    false_alarm_hz: 0.01
  sound:                        # sound source localisation (IPD / IID): bearing only
    range_m: 3.0                # errors under 3 deg closer than about 3 m (Sec. 2.1.2 (3))
    bearing_sigma_deg: 3.0
    scan_hz: 5.0                # localisation frames per second; the loudest source is reported
    detection_prob: 0.8         # per frame while somebody in range makes sound
    false_alarm_hz: 0.2         # noise, reflections
  face:                         # face localisation (12 x 12 px faces at 4-5 m, Sec. 2.1.2 (4))
    range_m: 4.5
    bearing_sigma_deg: 1.0      # a face box's centre, a few pixels of a head camera
    range_sigma_m: 0.03         # range from face size: sigma_r = 0.03 + 0.02 r^2
    range_sigma_per_m2: 0.02    #   (one pixel of a 12-px face at 4.5 m is 8 %)
    range_rel_sigma: 0.06       # faces differ in size: a per-person range bias of 6 %
    scan_hz: 5.0
    detection_prob: 0.85        # per frame, for a face turned toward the robot ...
    detection_fade_from_m: 3.5  # ... falling linearly beyond 3.5 m ...
    detection_prob_at_range: 0.4  # ... to 0.4 at 4.5 m
    facing_half_angle_deg: 60.0 # faces turned further away are not found
    false_alarm_hz: 0.1

paper:                          # the friendliness space map, eqs. 1-5
  damping_per_s: {tactile: 0.3, speech: 0.5, sound: 0.5, face: 0.2}   # d_k of eq. 1 [1/s]
  comfort_damping_per_s: 0.1    # d_C of eq. 4 [1/s]
  W_L: 1.0                      # eq. 5, the paper makes W_C > W_L
  W_C: 2.0
  nobody_threshold: 1.2         # nobody when max I < 1.2: two fresh functions or a stimulus
  tactile_half_width_deg: 45.0  # a touch marks the intimate cells within 45 deg of the sensor
  band_cover_fraction: 0.5      # a function's area: the bands it covers for half their depth

evidence:                       # our decaying evidence grid (docs/partner.md)
  functions:
    tactile: {hit_log_odds: 2.0, tau_s: 6.0, clamp_min: 0.0, clamp_max: 3.0}
    speech: {hit_log_odds: 1.0, tau_s: 4.0, clamp_min: 0.0, clamp_max: 1.0}
    sound:                      # people are silent most of the time: silence says little
      hit_log_odds: 0.8
      tau_s: 4.0
      clamp_min: -0.5
      clamp_max: 2.5
      report_rate_hz: 4.0       # scan_hz x detection_prob while sounding
      unseen_prob: 0.8          # share of the time a present person is silent
      unseen_mean_s: 6.0
      silence_grace_s: 0.2      # one frame
    face:
      hit_log_odds: 1.0
      free_log_odds: 1.0        # cells in front of a located face are free ...
      free_margin_m: 0.1        # ... except the person's own body
      tau_s: 8.0
      clamp_min: -2.0
      clamp_max: 6.0
      report_rate_hz: 4.25      # scan_hz x detection_prob for a face turned toward the robot
      unseen_prob: 0.25         # share of the time a present person looks away
      unseen_mean_s: 1.5        # for spells this long
      silence_grace_s: 0.2      # one frame
  tracking:                     # per-person position filters that locate the partner (IMM EKF)
    stand_speed_sigma_m_s: 0.005  # a standing person's feet drift (weight shifts) [m/s per axis]
    walk_speed_sigma_m_s: 0.7   # walking velocity spread per axis [m/s] ...
    walk_speed_tau_s: 2.0       # ... kept for about this long [s]
    start_walk_hz: 0.1          # a standing person starts walking [1/s]
    stop_walk_hz: 0.3           # a walking person stops [1/s]
    sway_sigma_m: 0.025         # the head (where faces are located) sways around the feet [m] ...
    sway_tau_s: 1.5             # ... over about this long [s]
    gate_chi2: 13.8             # a face joins a track within this Mahalanobis distance (99.9 %, 2 dof)
    new_sigma_m: 1.0            # a new track's feet-position spread before its first face [m]
    min_touch_weight: 0.05      # a touch constrains the likeliest toucher when it is at least this likely
    drop_sigma_m: 1.0           # tracks more uncertain than this are dropped [m]
  prior_prob: 0.05              # a few people among 96 cells
  log_odds_min: -6.0
  log_odds_max: 6.0
  W_L: 1.0                      # friendliness = p (W_L (proximity + attention + engagement) + W_C comfort)
  W_C: 2.0
  proximity_gain: 0.0           # no band is preferred: a call counts wherever it comes from
  proximity_scale_m: 1.5
  gaze_gain: 1.0                # attention (up to 1, as engagement): a face turned to the robot more than ...
  gaze_threshold: 0.35          # ... 35 % of the time (share of the expected face reports received)
  sound_engagement_gain: 0.25   # engagement per second of localised voice, shared by responsibility
  attention_reports: 16.0       # attention window: this many faces at the estimated face rate ...
  attention_window_min_s: 2.0   # ... but at least ...
  attention_window_max_s: 10.0  # ... and at most this long
  attention_min_exposure_s: 3.0 # a cell whose faces began a moment ago is judged on the faces expected since, at least this long
  rate_tau_s: 10.0              # the face and sound report rates are estimated from the log ...
  face_found_prior: 0.6         # faces found per frame, assumed until the log tells (the file's detection_prob is the best case)
  min_rate_hz: 0.3              # ... and never below this
  engagement_gain: 0.5          # per recognised utterance, shared by responsibility
  engagement_tau_s: 10.0
  speech_sound_window_s: 2.0    # sound bearings this recent tell who spoke
  comfort_gain: 0.6             # per touch stimulus, +-, shared by responsibility
  comfort_tau_s: 20.0
  comfort_reach_m: 1.2          # who touched or spoke: the likeliest person of the sector within 1.2 m
  nobody_threshold: 0.25        # a new partner needs this friendliness ...
  release_threshold: 0.2        # ... and keeps it down to this (hysteresis)
  switch_margin: 0.4            # another cell must beat the partner by this (0.4 of a call) ...
  switch_dwell_s: 2.0           # ... at every step over this long (friendliness dips between sparse reports; a pat takes over at once)
  call_attention: 0.9           # a face seen at this attention is a call act (as words, a voice or a pat are) ...
  call_occupancy: 0.2           # ... and a partner who made one keeps qualifying down to this occupancy ...
  call_hold_s: 3.0              # ... for this long after it (its silence since is a partner's, not a departure)
  call_rise: 0.02               # engagement or comfort rising by this (against its decay) is words, a voice, a pat
  min_occupancy: 0.5            # and the cell must probably hold somebody
  position_tau_s: 0.5           # the partner's range: faces of the last half second
  settle_tau_s: 4.0             # the partner's bearing: faces of the last 4 s (a head sways) ...
  move_gate_m: 0.1              # ... unless the last half second moved 10 cm across the ray
