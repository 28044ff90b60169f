# A wind gust on the plant, in libcosim's scenario format (also loadable by libcosim's scenario manager).
defaults:
  model: plant
  action: override
events:
  - time: 12.0
    variable: wind.vx
    value: 0.5          # [m/s]
  - time: 12.0
    variable: wind.vy
    value: 0.3          # [m/s]
  - time: 16.0
    variable: wind.vx
    action: reset
  - time: 16.0
    variable: wind.vy
    action: reset
end: 40.0
