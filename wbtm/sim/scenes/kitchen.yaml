# Kitchen scene of the Watch-n-Patch-style simulator (wbtm.sim). Data only. World frame: metres,
# floor at y = 0, y up. Two kitchens (folders kitchen1, kitchen2); kitchen2 is mirrored in x and
# recoloured, as if recorded in a second room. Labels go to kitchen_class/ like the real layout.
name: kitchen
folders: [kitchen1, kitchen2]
mirror_folders: [kitchen2]
class_table_size: 16
room: {x: [-2.5, 2.5], z: [0.0, 5.0], height: 2.7,
       floor: [150, 150, 140], floor_texture: tiles, wall: [214, 206, 184], ceiling: [230, 230, 226]}
walk_area: {x: [-1.0, 1.2], z: [2.2, 3.8]}
start: [-1.8, 1.2]
views:
  - {pos: [0.2, 1.6, 0.9], look: [0.16, 0.9, 4.2]}
  - {pos: [1.0, 1.75, 1.0], look: [0.0, 0.9, 4.2]}
  - {pos: [-1.2, 1.65, 1.3], look: [-0.14, 0.9, 4.2]}
furniture:
  - {name: counter, center: [-0.3, 0.45, 4.7], size: [3.6, 0.9, 0.6], color: [226, 222, 212], texture: cabinets}
  - {name: backsplash, center: [-0.3, 1.25, 4.98], size: [3.6, 0.7, 0.04], color: [180, 196, 200], texture: tiles}
  - {name: upper_cabinets, center: [-0.3, 1.95, 4.82], size: [3.6, 0.7, 0.35], color: [200, 192, 170], texture: cabinets}
  - {name: fridge, center: [2.0, 0.9, 4.65], size: [0.8, 1.8, 0.7], color: [236, 238, 240], texture: fridge}
  - {name: sink, center: [-0.3, 0.905, 4.65], size: [0.6, 0.015, 0.42], color: [150, 156, 162]}
  - {name: kettle_base, center: [0.7, 0.91, 4.65], size: [0.2, 0.02, 0.2], color: [30, 30, 30]}
  - {name: table, center: [-1.7, 0.37, 3.1], size: [0.7, 0.74, 0.9], color: [160, 120, 80], texture: wood}
  - {name: door, center: [-2.49, 1.02, 0.9], size: [0.04, 2.04, 0.9], color: [110, 80, 50], texture: wood}
points:
  fridge_handle: [1.67, 1.05, 4.28]
  fridge_inside: [1.95, 1.2, 4.45]
  microwave_door: [-1.6, 1.07, 4.5]
  microwave_button: [-1.33, 1.1, 4.52]
  microwave_inside: [-1.55, 0.98, 4.72]
  counter_spot: [0.15, 0.96, 4.55]
  milk_spot: [0.35, 0.99, 4.55]
  food_spot: [-0.9, 0.94, 4.55]
  tap: [-0.3, 1.12, 4.7]
  kettle_switch: [0.7, 0.95, 4.5]
  table_spot: [-1.5, 0.8, 3.1]
  kettle_spot: [0.25, 1.01, 4.6]
places:
  fridge: {stand: [1.85, 3.7], face: [1.85, 5.0]}
  counter: {stand: [0.2, 3.95], face: [0.2, 5.0]}
  food: {stand: [-0.9, 3.95], face: [-0.9, 5.0]}
  microwave: {stand: [-1.5, 3.95], face: [-1.5, 5.0]}
  sink: {stand: [-0.3, 3.95], face: [-0.3, 5.0]}
  kettle: {stand: [0.7, 3.95], face: [0.7, 5.0]}
  table: {stand: [-1.0, 3.1], face: [-2.5, 3.1]}
  exit: {stand: [-2.95, 0.9], face: [-4.0, 0.9], outside: true}
objects:
  - {name: milk, shape: box, size: [0.08, 0.2, 0.08], color: [240, 240, 236], texture: label,
     home: [1.95, 1.2, 4.5], hidden_at_home: true}
  - {name: cup, shape: cylinder, size: [0.08, 0.1, 0.08], color: [200, 40, 40],
     home: [0.1, 0.95, 4.55]}
  - {name: food, shape: box, size: [0.16, 0.07, 0.16], color: [230, 170, 60], texture: label,
     home: [-0.9, 0.935, 4.6]}
  - {name: kettle, shape: cylinder, size: [0.16, 0.22, 0.16], color: [170, 172, 178],
     home: [0.7, 1.03, 4.65]}
  - {name: microwave, shape: box, size: [0.5, 0.3, 0.4], color: [60, 60, 64], movable: false,
     home: [-1.55, 1.05, 4.75], screen: {face: -z, on: [250, 210, 120], off: [35, 35, 38], start: off}}
actions:                      # ids and names exactly as the real kitchen class table
  - id: 1
    name: fetch-from-fridge
    object: milk
    phases:
      - place: fridge
        frames: [60, 100]
        keys:
          - {t: 0.0, R: rest, L: rest}
          - {t: 0.2, R: pt:fridge_handle, contact: true}
          - {t: 0.35, R: [0.1, -0.45, 0.2], head: 0.1}
          - {t: 0.55, L: obj, lean: 0.2, head: 0.2}
          - {t: 0.62, L: obj, grasp: L}
          - {t: 0.78, L: carry, R: pt:fridge_handle, lean: 0.0}
          - {t: 1.0, R: rest, L: carry, head: 0.0}
  - id: 2
    name: put-back-to-fridge
    object: milk
    phases:
      - place: counter
        frames: [20, 35]
        keys:
          - {t: 0.0, L: rest}
          - {t: 0.45, L: obj, lean: 0.25}
          - {t: 0.55, L: obj, grasp: L}
          - {t: 1.0, L: carry, lean: 0.0}
      - place: fridge
        frames: [55, 90]
        keys:
          - {t: 0.0, R: rest, L: carry}
          - {t: 0.2, R: pt:fridge_handle, contact: true}
          - {t: 0.35, R: [0.1, -0.45, 0.2]}
          - {t: 0.55, L: pt:fridge_inside, lean: 0.2, head: 0.2}
          - {t: 0.62, L: pt:fridge_inside, release: L, to: home}
          - {t: 0.8, L: rest, R: pt:fridge_handle, lean: 0.0}
          - {t: 1.0, R: rest, head: 0.0}
  - id: 3
    name: prepare-food
    object: food
    phases:
      - place: food
        frames: [90, 200]
        keys:
          - {t: 0.0, R: rest, L: rest}
          - {t: 0.12, R: pt:food_spot, L: pt:food_spot, lean: 0.3, head: 0.5,
             wiggle: {hand: R, amp: [0.03, 0.05, 0.06], hz: 2.0}}
          - {t: 0.88, R: pt:food_spot, L: pt:food_spot, contact: true}
          - {t: 1.0, R: rest, L: rest, lean: 0.0, head: 0.1}
  - id: 5
    name: microwaving
    object: food
    phases:
      - place: food
        frames: [20, 35]
        keys:
          - {t: 0.0, R: rest}
          - {t: 0.45, R: obj, lean: 0.25}
          - {t: 0.55, R: obj, grasp: R}
          - {t: 1.0, R: carry, lean: 0.0}
      - place: microwave
        frames: [60, 100]
        keys:
          - {t: 0.0, R: carry, L: rest}
          - {t: 0.2, L: pt:microwave_door, contact: true}
          - {t: 0.32, L: [0.25, 0.35, 0.25]}
          - {t: 0.5, R: pt:microwave_inside, lean: 0.2}
          - {t: 0.58, R: pt:microwave_inside, release: R, to: pt:microwave_inside, hide: true}
          - {t: 0.72, R: rest, L: pt:microwave_door}
          - {t: 0.85, L: pt:microwave_button, set: {screen: on}}
          - {t: 1.0, L: rest, lean: 0.0}
  - id: 7
    name: fetch-from-oven
    object: food
    phases:
      - place: microwave
        frames: [55, 90]
        keys:
          - {t: 0.0, R: rest, L: rest}
          - {t: 0.2, L: pt:microwave_door, contact: true, set: {screen: off}}
          - {t: 0.35, L: [0.25, 0.35, 0.25]}
          - {t: 0.55, R: obj, lean: 0.2}
          - {t: 0.62, R: obj, grasp: R}
          - {t: 0.8, R: carry, L: pt:microwave_door, lean: 0.0}
          - {t: 1.0, L: rest}
      - place: table
        frames: [25, 40]
        keys:
          - {t: 0.0, R: carry}
          - {t: 0.5, R: pt:table_spot, lean: 0.3}
          - {t: 0.6, R: pt:table_spot, release: R, to: pt:table_spot}
          - {t: 1.0, R: rest, lean: 0.0}
  - id: 8
    name: pouring
    object: milk
    phases:
      - place: counter
        frames: [60, 120]
        keys:
          - {t: 0.0}
          - {t: 0.2, L: [0.42, -0.05, 0.15], lean: 0.2, head: 0.4}
          - {t: 0.3, L: [0.42, -0.05, 0.25], wiggle: {hand: L, amp: [0.02, 0.04, 0.05], hz: 0.6}}
          - {t: 0.75, L: [0.42, -0.05, 0.22]}
          - {t: 0.88, L: pt:milk_spot, release: L, to: pt:milk_spot}
          - {t: 1.0, L: rest, lean: 0.0, head: 0.1}
  - id: 9
    name: drinking
    object: cup
    phases:
      - place: counter
        frames: [50, 100]
        keys:
          - {t: 0.0, R: rest}
          - {t: 0.2, R: obj, lean: 0.2}
          - {t: 0.28, R: obj, grasp: R}
          - {t: 0.45, R: mouth, lean: -0.05, head: -0.35,
             wiggle: {hand: R, amp: [0.01, 0.01, 0.02], hz: 0.8}}
          - {t: 0.7, R: mouth, head: -0.3}
          - {t: 0.85, R: pt:counter_spot, release: R, to: pt:counter_spot, lean: 0.2, head: 0.0}
          - {t: 1.0, R: rest, lean: 0.0}
  - id: 10
    name: leave-kitchen
    phases:
      - {place: exit, frames: [6, 12], keys: [{t: 0.0}, {t: 1.0}]}
  - id: 11
    name: fill-kettle
    object: kettle
    phases:
      - place: kettle
        frames: [20, 35]
        keys:
          - {t: 0.0, R: rest}
          - {t: 0.45, R: obj, lean: 0.2}
          - {t: 0.55, R: obj, grasp: R}
          - {t: 1.0, R: carry, lean: 0.0}
      - place: sink
        frames: [60, 120]
        keys:
          - {t: 0.0, R: carry, L: rest}
          - {t: 0.2, R: [0.45, -0.05, 0.1], L: pt:tap, lean: 0.2, contact: true}
          - {t: 0.3, L: [0.3, 0.15, 0.3], wiggle: {hand: R, amp: [0.01, 0.01, 0.02], hz: 0.5}}
          - {t: 0.8, L: pt:tap}
          - {t: 1.0, R: carry, L: rest, lean: 0.0}
  - id: 14
    name: plug-in-kettle
    object: kettle
    phases:
      - place: kettle
        frames: [40, 70]
        keys:
          - {t: 0.0, R: carry}
          - {t: 0.4, R: obj, lean: 0.25}
          - {t: 0.5, R: obj, release: R, to: home}
          - {t: 0.75, R: pt:kettle_switch, contact: true, crouch: 0.05}
          - {t: 1.0, R: rest, lean: 0.0, crouch: 0.0}
  - id: 16
    name: move-kettle
    object: kettle
    phases:
      - place: kettle
        frames: [45, 80]
        keys:
          - {t: 0.0, R: rest}
          - {t: 0.3, R: obj, lean: 0.2}
          - {t: 0.4, R: obj, grasp: R}
          - {t: 0.6, R: [0.35, -0.3, 0.25], lean: 0.1}
          - {t: 0.8, R: pt:kettle_spot, release: R, to: pt:kettle_spot}
          - {t: 1.0, R: rest, lean: 0.0}
grammar:
  chains:
    - {actions: [fetch-from-fridge, pouring, put-back-to-fridge, drinking], p: 0.6}
    - {actions: [prepare-food, microwaving, fetch-from-oven], p: 0.5}
    - {actions: [fill-kettle, plug-in-kettle, move-kettle], p: 0.5}
  free: []
  final: [{action: leave-kitchen, p: 0.8}]
  min_actions: 2
  max_actions: 7
  forgettable:
    put-back-to-fridge: milk
    fetch-from-oven: microwave
    fill-kettle: kettle
    plug-in-kettle: kettle
    drinking: cup
