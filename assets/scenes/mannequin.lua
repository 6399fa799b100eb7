-- In place of the paper's dancing human: a moving body of capsules wearing a cloth tube. The
-- tube (assets/meshes/tube.obj from make_surfaces.py: radius 0.2 m, 0.6 m long, 3,072 triangles)
-- hangs from its top ring around a torso capsule; the torso twists back and forth about the
-- vertical and sways 10 cm from side to side at 1 Hz, carrying the ring (the tube's lower part
-- lags and swings against the torso), and two arm capsules swing forward and back beside the tube.
-- Strain limits [0.95, 1.05]; 1 s.
local twist = function(t) return 0.5 * math.sin(2 * math.pi * t) end  -- rad
local swing = function(t) return 0.6 * math.sin(2 * math.pi * t) end  -- rad
local sway = function(t) return {0.1 * math.sin(2 * math.pi * t), 0, 0} end  -- m

return {
  name = "mannequin",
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

  meshes = {
    { name = "shirt", material = "cotton", file = "../meshes/tube.obj", translate = {0, 0.55, 0} },
  },

  pins = {
    { name = "collar", mesh = "shirt", where = function(x, y, z) return y > 1.149 end },
  },

  obstacles = {
    { name = "torso", capsule = { radius = 0.17, length = 0.6 }, position = {0, 0.85, 0} },
    { name = "left_arm", capsule = { radius = 0.05, length = 0.5 }, position = {0.29, 0.85, 0} },
    { name = "right_arm", capsule = { radius = 0.05, length = 0.5 }, position = {-0.29, 0.85, 0} },
  },

  collisions = { response = "sdp", thickness = 2e-3 },

  on_step = function(t, step)
    local torso = { axis = {0, 1, 0}, angle = twist(t), center = {0, 0.85, 0} }
    local d = sway(t)
    -- the arms swing about their shoulders (0.3 m above their centres), in opposition
    return {
      collar = { rotate = torso, translate = d },
      torso = { rotate = torso, translate = d },
      left_arm = { rotate = { axis = {1, 0, 0}, angle = swing(t), center = {0.29, 1.15, 0} }, translate = d },
      right_arm = { rotate = { axis = {1, 0, 0}, angle = -swing(t), center = {-0.29, 1.15, 0} }, translate = d },
    }
  end,

  render = {
    every = 5,
    camera = { eye = {1.2, 1.2, -1.4}, target = {0, 0.8, 0}, fov = 45 },
  },
}
