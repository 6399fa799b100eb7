-- After the paper's Table 1 ("twisting"): three layers fall on a ball and are twisted. Three
-- sheets of 1,152 triangles, 1.5 cm apart, each held by a small patch at its centre, drape over a
-- ball; from t = 0.3 s the patches (and the ball) turn about the vertical at 3 rad/s, winding the
-- layers around the ball and against each other. Collision handling has no friction, so it is the
-- held patches, not the ball's spin, that twist the cloth. Strain limits [0.95, 1.05]; 1 s.
local layer = function(name, y)
  return { name = name, material = "cotton",
           grid = { size = {0.9, 0.9}, resolution = {24, 24}, center = {0, y, 0}, plane = "xz" } }
end
local patch = function(name)
  return { name = name .. "_centre", mesh = name, where = function(x, y, z) return x * x + z * z < 0.04 ^ 2 end }
end
local spin = 3.0  -- rad/s
local turn = function(t) return t > 0.3 and spin * (t - 0.3) or 0 end

return {
  name = "twisting_cloth",
  dt = 1 / 100,          -- s
  steps = 100,
  gravity = {0, -9.81, 0},

  materials = {
    cotton = {
      kind = "cloth",
      density = 0.1,      -- kg/m^2
      stretch = 500,      -- N/m
      shear = 50,         -- N/m
      bend = 3e-5,        -- N m
      damping = { mass = 0.1 },      -- 1/s
      strain_limits = {0.95, 1.05},
      strain_limiting = { solver = "ipm", mode = "local" },
    },
  },

  meshes = { layer("bottom", 0.47), layer("middle", 0.485), layer("top", 0.5) },
  pins = { patch("bottom"), patch("middle"), patch("top") },

  obstacles = {
    { name = "ball", sphere = { radius = 0.2 }, position = {0, 0.25, 0} },
  },

  collisions = { response = "sdp", thickness = 2e-3 },

  on_step = function(t, step)
    local r = { axis = {0, 1, 0}, angle = turn(t), center = {0, 0, 0} }
    return { bottom_centre = { rotate = r }, middle_centre = { rotate = r }, top_centre = { rotate = r },
             ball = { rotate = r } }
  end,

  render = {
    every = 5,
    camera = { eye = {1.1, 1.0, -1.2}, target = {0, 0.3, 0}, fov = 45 },
  },
}
