# A surgical tool's shaft passes over the static markers (fully hidden for a while): the tracker's
# occlusion and re-acquisition test.
motion:
  path: static
occlusion:
  kind: tool_pass
  tool_pass_start_s: 2
  tool_pass_speed_mm_s: 20
