# Office scene of the Watch-n-Patch-style simulator (wbtm.sim). Data only: adding a scene needs
# no code change. World frame: metres, floor at y = 0, y up, right-handed (x, y, z).
name: office
folders: [office]             # scene folders written on disk; videos alternate between them
class_table_size: 43          # length of office_classname.mat (unused ids are empty entries)
room: {x: [-2.0, 2.0], z: [0.0, 4.6], height: 2.8,
       floor: [118, 104, 88], floor_texture: checker, wall: [196, 190, 176], ceiling: [225, 225, 220]}
walk_area: {x: [-1.2, 0.5], z: [1.5, 3.5]}
start: [-1.3, 1.8]            # where the person stands when the video starts (x, z)
views:                        # camera position and look-at point, world metres
  - {pos: [-0.9, 1.4, 1.1], look: [1.0, 0.85, 3.2]}
  - {pos: [1.7, 1.6, 0.4], look: [0.3, 0.8, 3.2]}
  - {pos: [1.9, 1.75, 1.3], look: [-0.3, 0.8, 3.6]}
furniture:                    # static boxes: centre, size, colour (RGB), texture
  - {name: desk_top, center: [1.64, 0.72, 2.9], size: [0.72, 0.04, 1.4], color: [140, 100, 62], texture: wood}
  - {name: desk_side_a, center: [1.64, 0.35, 2.23], size: [0.72, 0.7, 0.04], color: [125, 90, 56], texture: wood}
  - {name: desk_side_b, center: [1.64, 0.35, 3.57], size: [0.72, 0.7, 0.04], color: [125, 90, 56], texture: wood}
  - {name: desk_back, center: [1.98, 0.35, 2.9], size: [0.04, 0.7, 1.3], color: [110, 80, 50], texture: wood}
  - {name: chair_seat, center: [0.8, 0.23, 2.9], size: [0.42, 0.46, 0.42], color: [40, 40, 48]}
  - {name: chair_back, center: [0.57, 0.72, 2.9], size: [0.05, 0.5, 0.42], color: [40, 40, 48]}
  - {name: shelf, center: [0.6, 0.95, 4.4], size: [1.2, 1.9, 0.4], color: [120, 84, 50], texture: shelves}
  - {name: door, center: [-1.99, 1.02, 1.6], size: [0.04, 2.04, 0.9], color: [92, 64, 40], texture: wood}
  - {name: cabinet, center: [-1.7, 0.45, 3.9], size: [0.6, 0.9, 1.0], color: [170, 170, 175]}
  - {name: poster, center: [-0.7, 1.5, 4.59], size: [0.7, 0.5, 0.02], color: [60, 110, 160], texture: stripes}
points:                       # named world points used by the motions (x, y, z)
  keyboard: [1.4, 0.78, 2.9]
  monitor_button: [1.5, 0.8, 3.15]
  book_spot: [1.42, 0.77, 2.45]
  item_spot: [1.45, 0.8, 3.4]
  book_slot: [0.75, 1.15, 4.18]
places:                       # where the person stands (x, z) and the point faced (x, z)
  desk: {stand: [1.0, 2.9], face: [2.0, 2.9]}
  desk_side: {stand: [1.0, 3.4], face: [2.0, 3.4]}
  shelf: {stand: [0.75, 3.7], face: [0.75, 4.6]}
  exit: {stand: [-2.6, 1.6], face: [-4.0, 1.6], outside: true}
objects:
  - {name: book, shape: box, size: [0.16, 0.23, 0.04], color: [170, 40, 36], texture: label,
     home: [0.75, 1.13, 4.17]}
  - {name: item, shape: box, size: [0.28, 0.22, 0.12], color: [34, 70, 120], texture: stripes,
     home: [1.45, 0.85, 3.4], start_in_hand: {when: put-down-item, hand: L}}
  - {name: monitor, shape: box, size: [0.06, 0.36, 0.56], color: [25, 25, 28], movable: false,
     home: [1.85, 0.98, 2.9], screen: {face: -x, on: [150, 190, 235], off: [18, 18, 22], start: off}}
actions:                      # ids and names exactly as the real office class table
  - id: 1
    name: reading
    object: book
    phases:
      - place: desk
        frames: [150, 300]
        keys:
          - {t: 0.0}
          - {t: 0.12, sit: 1, R: chest, L: chest, head: 0.45}
          - {t: 0.2, R: [0.36, -0.1, 0.3], L: [0.36, 0.1, 0.3], head: 0.6,
             wiggle: {hand: R, amp: [0.04, 0.08, 0.03], hz: 0.4}}
          - {t: 0.85, R: [0.36, -0.1, 0.3], L: [0.36, 0.1, 0.3], head: 0.55}
          - {t: 0.93, R: pt:book_spot, release: R, to: pt:book_spot, lean: 0.25}
          - {t: 1.0, R: rest, L: rest, sit: 1, lean: 0.0, head: 0.1}
  - id: 2
    name: walking
    phases:
      - {place: wander, frames: [10, 20], keys: [{t: 0.0}, {t: 1.0, head: 0.1}]}
      - {place: wander, frames: [10, 25], keys: [{t: 0.0}, {t: 1.0, head: 0.0}]}
  - id: 10
    name: leave-office
    phases:
      - {place: exit, frames: [6, 12], keys: [{t: 0.0}, {t: 1.0}]}
  - id: 18
    name: fetch-book
    object: book
    phases:
      - place: shelf
        frames: [45, 80]
        keys:
          - {t: 0.0, R: rest}
          - {t: 0.4, R: obj, head: 0.2, lean: 0.1}
          - {t: 0.5, R: obj, grasp: R}
          - {t: 0.9, R: chest, lean: 0.0}
          - {t: 1.0, R: carry}
  - id: 19
    name: put-back-book
    object: book
    phases:
      - place: desk
        frames: [30, 50]
        keys:
          - {t: 0.0, sit: 1}
          - {t: 0.35, R: obj, lean: 0.3, sit: 0.5}
          - {t: 0.5, R: obj, grasp: R, sit: 0.2}
          - {t: 1.0, R: carry, lean: 0.0, sit: 0}
      - place: shelf
        frames: [35, 60]
        keys:
          - {t: 0.0, R: carry}
          - {t: 0.45, R: pt:book_slot, head: 0.15, lean: 0.1}
          - {t: 0.55, R: pt:book_slot, release: R, to: home}
          - {t: 1.0, R: rest, lean: 0.0, head: 0.0}
  - id: 20
    name: put-down-item
    object: item
    phases:
      - place: desk_side
        frames: [35, 60]
        keys:
          - {t: 0.0, L: carry}
          - {t: 0.45, L: pt:item_spot, lean: 0.35, crouch: 0.06}
          - {t: 0.55, L: pt:item_spot, release: L, to: pt:item_spot}
          - {t: 1.0, L: rest, lean: 0.0, crouch: 0.0}
  - id: 23
    name: take-item
    object: item
    phases:
      - place: desk_side
        frames: [35, 60]
        keys:
          - {t: 0.0, L: rest}
          - {t: 0.45, L: obj, lean: 0.35, crouch: 0.06}
          - {t: 0.55, L: obj, grasp: L}
          - {t: 1.0, L: carry, lean: 0.0, crouch: 0.0}
  - id: 38
    name: play-computer
    object: monitor
    phases:
      - place: desk
        frames: [150, 320]
        keys:
          - {t: 0.0}
          - {t: 0.08, sit: 1, R: pt:keyboard, L: pt:keyboard, head: 0.1, lean: 0.1,
             wiggle: {hand: B, amp: [0.03, 0.06, 0.015], hz: 2.5}}
          - {t: 0.9, R: pt:keyboard, L: pt:keyboard, head: 0.05}
          - {t: 1.0, R: rest, L: rest, sit: 1, lean: 0.0}
  - id: 42
    name: turn-on-monitor
    object: monitor
    phases:
      - place: desk
        frames: [30, 55]
        keys:
          - {t: 0.0, R: rest}
          - {t: 0.45, R: pt:monitor_button, lean: 0.3, head: 0.2}
          - {t: 0.55, R: pt:monitor_button, contact: true, set: {screen: on}}
          - {t: 1.0, R: rest, lean: 0.0, head: 0.0}
  - id: 43
    name: turn-off-monitor
    object: monitor
    phases:
      - place: desk
        frames: [30, 55]
        keys:
          - {t: 0.0, R: rest}
          - {t: 0.45, R: pt:monitor_button, lean: 0.3, head: 0.2}
          - {t: 0.55, R: pt:monitor_button, contact: true, set: {screen: off}}
          - {t: 1.0, R: rest, lean: 0.0, head: 0.0}
grammar:
  chains:                     # actions that co-occur, in a fixed order; chains interleave freely
    - {actions: [fetch-book, reading, put-back-book], p: 0.65}
    - {actions: [turn-on-monitor, play-computer, turn-off-monitor], p: 0.7}
    - {actions: [put-down-item, take-item], p: 0.5}
  free: [{action: walking, p: 0.3}]    # inserted anywhere
  final: [{action: leave-office, p: 0.8}]
  min_actions: 2
  max_actions: 7
  forgettable:                # action -> the object whose last-frame box marks it (FO-Acc)
    put-back-book: book
    turn-off-monitor: monitor
    take-item: item
