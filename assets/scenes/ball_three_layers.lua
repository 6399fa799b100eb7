-- After the paper's Table 1 ("hanging"): a ball hits three hanging layers. Three sheets of
-- 2,048 triangles each, 2 cm apart, held by their top corners and strain limited to
-- [0.95, 1.05]; a rigid ball (1.5 m/s forward, 0.8 m/s down) strikes them below the middle,
-- presses them together and passes under their lower edges. 0.8 s of simulated time.
local layer = function(name, z)
  return { name = name, material = "cotton",
           grid = { size = {1, 1}, resolution = {32, 32}, center = {0, 1, z}, plane = "xy" } }
end
local corners = function(name)
  return { name = name .. "_corners", mesh = name,
           where = function(x, y, z) return y > 1.499 and math.abs(x) > 0.499 end }
end

return {
  name = "ball_three_layers",
  dt = 1 / 100,          -- s
  steps = 80,
  gravity = {0, -9.81, 0},

  materials = {
    cotton = {
      kind = "cloth",
      density = 0.1,      -- kg/m^2
      stretch = 500,      -- N/m
      shear = 50,         -- N/m
      bend = 3e-5,        -- N m
      damping = { mass = 0.05 },     -- 1/s
      strain_limits = {0.95, 1.05},
      strain_limiting = { solver = "ipm", mode = "local" },
    },
  },

  meshes = { layer("front", 0), layer("middle", 0.02), layer("back", 0.04) },
  pins = { corners("front"), corners("middle"), corners("back") },

  obstacles = {
    { name = "ball", sphere = { radius = 0.15 }, position = {0, 0.95, -0.4}, velocity = {0, -0.5, 1.0} },
  },

  collisions = { response = "sdp", thickness = 2e-3 },

  render = {
    every = 5,
    camera = { eye = {1.6, 1.3, -1.6}, target = {0, 0.9, 0.1}, fov = 45 },
  },
}
