# Hand-written notes of the task pages (tools/task_pages.py puts them on docs/tasks/<Task>.md).
# what: what the task is; hard: what makes it hard; more: further Markdown (optional);
# frame: the step its picture shows (default 30).
# A task without an entry still gets its page, from its YAML's description.
Carry:
  what: "the paper's three rigid grasps (Fig. 5), random target (x 0.05-0.3 m, y 0.05-0.35 m, phi -0.3-0.7 rad) and start"
  hard: "nothing much: the expert's home ground, a sanity check for learners"
CarryLockedJoint:
  what: "one random joint of a random arm locked for the episode (Fig. 6a)"
  hard: "that arm moves on 3 joints, its `A` square and near-singular postures common"
CarryPointContact:
  what: "every arm pushes through a point contact (Fig. 6b)"
  hard: "no moments: orientation is barely damped and the expert is slow; learning can beat it"
  more: |
    The expert's failures are timeouts: the orientation swings for longer than 15 s (see
    [the paper reproduced](../paper.md#where-the-papers-claims-hold-and-where-they-dont)). With
    `inertia="auto"` the expert succeeds in every episode ([beyond the paper](../beyond-the-paper.md#point-contacts-that-settle-inertia-auto)).
CarrySlide:
  what: "arm 2 slides along the top face (eq. 38, Fig. 6c) while two arms carry"
  hard: "a moving contact; one arm contributes no force"
CarryJointFailure:
  what: "a joint of one arm locks at a random moment (0.5-4 s)"
  hard: "the paper's failure tolerance: the team must re-plan mid-motion (feasibility checked along the expert's path)"
  more: |
    In the physics world a joint that fails while it moves is braked to a stop over
    `PhysicsParams.lock_time` (20 ms) and then held ([the worlds](../worlds.md#the-expert-in-both-worlds)).
CarryTwoArm:
  what: "a 4-link and a 5-link arm"
  hard: "fewer arms, different lengths"
CarryFourArm:
  what: "four arms of 4, 3, 5, 4 links; from v2 arms 2 and 3 start 10 cm apart (`four_arm_apart.yaml`)"
  hard: "a 3-link arm with a square `A`, padding, crowding (in pymunk the arms collide: v0/v1 start arms 2 and 3 with their links overlapping, which tears arm 2's grasp in about half the episodes)"
CarryOnTime:
  what: "Carry's targets, but the object must arrive at T = 3 s (`arrival_time: 3.0`, fixed per task, so not observed): success needs a 0.5 s hold within 5 mm / 0.01 rad that *begins* inside `success.arrival_window: [2.0, 3.25]` s"
  hard: "timing, not just getting there: early or late is failure; the paper's autonomous expert (no arrival time) succeeds in 18%"
  more: |
    How the planner arrives on time: [arrival at a chosen time](../beyond-the-paper.md#arrival-at-a-chosen-time).
CarryHandover:
  what: "the paper's three arms carry the box; a free fourth arm approaches its bottom face from 0.5 s and joins on arrival, then arm_0 lets go and retreats"
  hard: "the agents change mid-episode (PettingZoo's `agents` grows, then shrinks); success counts only after the handover"
  frame: 86   # after the handover (t = 4.3 s)
  more: |
    How agents appear and leave, in every interface: [arms that leave and join](../beyond-the-paper.md#arms-that-leave-and-join).
CarryPhysics:
  what: "the paper's setup with physical masses: 0.8 kg links, 1 kg box, welds that break at 50 N, 30 N m motors"
  hard: "the plan meets inertia, limits and finite grips"
CarryHeavy:
  what: "a 120 kg box (grips 200 N)"
  hard: "the motors' 30 N m limits bind: the plan asks for more than they give"
CarryFriction:
  what: "arms 0 and 1 hold the side faces by Coulomb friction only (no joint); arm 2 welds"
  hard: "the grasp holds only while the arms squeeze, an internal force the paper's method leaves uncontrolled"
CarryObstacle:
  what: "a 6 cm post stands where the planned path drives the box into it (its position is in the observation); from v2 only where the arms can go around it (design doc eq. 13.13) and the expert sees it (`avoidance`)"
  hard: "going around: the post repels the box and the links and turns the box round it (design doc §13); v0/v1 draw posts the arms could only pass through (98 of 100 episodes)"
CarryDisturbance:
  what: "random pushes on the box (0.5 per s, 0.3 s, 25-50 N, up to 1 N m)"
  hard: "pushes comparable to the grip strength; hold on and recover"
