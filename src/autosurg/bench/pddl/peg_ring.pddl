; autosurg: the peg-and-ring domain of Ginesi et al. (IROS 2020) in PDDL, sequential
; semantics: the rules of the reference model (src/autosurg/reasoning/model.py), so that Fast
; Downward's optimal plan length can be compared with ours. tests/test_planning_pddl.py walks
; random states with unified-planning's sequential simulator and the model side by side and
; compares the applicable actions, the successors and the goal. Conditional effects are
; compiled into action variants so that optimal heuristics apply. (stuck ?a): ?a holds a ring
; that sits on a peg; (sharing ?a): both arms hold ?a's ring. The goal (problem_text): every
; goal ring on its peg and held by no arm.
(define (domain peg-ring)
  (:requirements :strips :typing :negative-preconditions)
  (:types arm ring peg loc)
  (:predicates
    (other ?a - arm ?b - arm)
    (ringloc ?r - ring ?l - loc) (pegloc ?p - peg ?l - loc) (is-center ?l - loc) (is-nowhere ?l - loc)
    (reach-ring ?a - arm ?r - ring) (reach-peg ?a - arm ?p - peg)
    (at ?a - arm ?l - loc)
    (moved ?r - ring) (on ?r - ring ?p - peg) (loose ?r - ring) (occupied ?p - peg)
    (in-hand ?a - arm ?r - ring) (holding ?a - arm) (closed ?a - arm)
    (stuck ?a - arm) (sharing ?a - arm))

  ; move(A,ring,C) to a ring not moved yet: reachable as sensed: with an empty hand; carrying a ring the other arm is not at; carrying a ring
  ; the other arm waits at, which leaves that arm at no place (nowhere)
  (:action move-ring-sensed
    :parameters (?a - arm ?b - arm ?r - ring ?l - loc ?from - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?from) (not (moved ?r)) (reach-ring ?a ?r)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l)) (not (holding ?a)))
    :effect (and (not (at ?a ?from)) (at ?a ?l)))
  (:action move-ring-sensed-carrying
    :parameters (?a - arm ?b - arm ?r - ring ?l - loc ?from - loc ?h - ring ?lh - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?from) (not (moved ?r)) (reach-ring ?a ?r)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l))
                       (in-hand ?a ?h) (ringloc ?h ?lh) (not (at ?b ?lh)))
    :effect (and (not (at ?a ?from)) (at ?a ?l)))
  (:action move-ring-sensed-leaving
    :parameters (?a - arm ?b - arm ?r - ring ?l - loc ?from - loc ?h - ring ?lh - loc ?n - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?from) (not (moved ?r)) (reach-ring ?a ?r)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l))
                       (in-hand ?a ?h) (ringloc ?h ?lh) (at ?b ?lh) (is-nowhere ?n))
    :effect (and (not (at ?a ?from)) (at ?a ?l) (not (at ?b ?lh)) (at ?b ?n)))
  ; move(A,ring,C) to a moved ring: reachable where its peg is: with an empty hand; carrying a ring the other arm is not at; carrying a ring
  ; the other arm waits at, which leaves that arm at no place (nowhere)
  (:action move-ring-on-peg
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg ?l - loc ?from - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?from) (moved ?r) (on ?r ?p) (reach-peg ?a ?p)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l)) (not (holding ?a)))
    :effect (and (not (at ?a ?from)) (at ?a ?l)))
  (:action move-ring-on-peg-carrying
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg ?l - loc ?from - loc ?h - ring ?lh - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?from) (moved ?r) (on ?r ?p) (reach-peg ?a ?p)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l))
                       (in-hand ?a ?h) (ringloc ?h ?lh) (not (at ?b ?lh)))
    :effect (and (not (at ?a ?from)) (at ?a ?l)))
  (:action move-ring-on-peg-leaving
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg ?l - loc ?from - loc ?h - ring ?lh - loc ?n - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?from) (moved ?r) (on ?r ?p) (reach-peg ?a ?p)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l))
                       (in-hand ?a ?h) (ringloc ?h ?lh) (at ?b ?lh) (is-nowhere ?n))
    :effect (and (not (at ?a ?from)) (at ?a ?l) (not (at ?b ?lh)) (at ?b ?n)))
  ; move(A,peg,P): with an empty hand; carrying a ring the other arm is not at; carrying a ring
  ; the other arm waits at, which leaves that arm at no place (nowhere)
  (:action move-peg
    :parameters (?a - arm ?b - arm ?p - peg ?l - loc ?from - loc)
    :precondition (and (other ?a ?b) (pegloc ?p ?l) (at ?a ?from) (reach-peg ?a ?p)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l)) (not (holding ?a)))
    :effect (and (not (at ?a ?from)) (at ?a ?l)))
  (:action move-peg-carrying
    :parameters (?a - arm ?b - arm ?p - peg ?l - loc ?from - loc ?h - ring ?lh - loc)
    :precondition (and (other ?a ?b) (pegloc ?p ?l) (at ?a ?from) (reach-peg ?a ?p)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l))
                       (in-hand ?a ?h) (ringloc ?h ?lh) (not (at ?b ?lh)))
    :effect (and (not (at ?a ?from)) (at ?a ?l)))
  (:action move-peg-leaving
    :parameters (?a - arm ?b - arm ?p - peg ?l - loc ?from - loc ?h - ring ?lh - loc ?n - loc)
    :precondition (and (other ?a ?b) (pegloc ?p ?l) (at ?a ?from) (reach-peg ?a ?p)
                       (not (stuck ?a)) (not (sharing ?a)) (not (at ?b ?l))
                       (in-hand ?a ?h) (ringloc ?h ?lh) (at ?b ?lh) (is-nowhere ?n))
    :effect (and (not (at ?a ?from)) (at ?a ?l) (not (at ?b ?lh)) (at ?b ?n)))
  ; move(A,center): the other arm, gripper open, is brought to the ring
  (:action move-center
    :parameters (?a - arm ?b - arm ?r - ring ?c - loc ?lr - loc ?froma - loc ?fromb - loc)
    :precondition (and (other ?a ?b) (is-center ?c) (ringloc ?r ?lr) (in-hand ?a ?r) (at ?a ?froma) (at ?b ?fromb)
                       (not (closed ?b)) (not (stuck ?a)) (not (sharing ?a)))
    :effect (and (not (at ?a ?froma)) (not (at ?b ?fromb)) (at ?a ?c) (at ?b ?lr)))
  ; grasp(A,ring,C) of a ring lying free
  (:action grasp-loose
    :parameters (?a - arm ?b - arm ?r - ring ?l - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?l) (not (closed ?a)) (loose ?r) (not (in-hand ?b ?r)))
    :effect (and (in-hand ?a ?r) (holding ?a) (closed ?a) (moved ?r)))
  ; grasp(A,ring,C) of a ring sitting on a peg: extraction needed before moving
  (:action grasp-on-peg
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg ?l - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?l) (not (closed ?a)) (on ?r ?p) (not (in-hand ?b ?r)))
    :effect (and (in-hand ?a ?r) (holding ?a) (closed ?a) (moved ?r) (stuck ?a)))
  ; grasp(B,ring,C) of the ring the other arm holds off any peg (hand-over)
  (:action grasp-handover
    :parameters (?a - arm ?b - arm ?r - ring ?l - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?l) (not (closed ?a)) (in-hand ?b ?r) (loose ?r))
    :effect (and (in-hand ?a ?r) (holding ?a) (closed ?a) (sharing ?a) (sharing ?b)))
  ; grasp(B,ring,C) of the ring the other arm holds on a peg (take-over)
  (:action grasp-takeover
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg ?l - loc)
    :precondition (and (other ?a ?b) (ringloc ?r ?l) (at ?a ?l) (not (closed ?a)) (in-hand ?b ?r) (on ?r ?p))
    :effect (and (in-hand ?a ?r) (holding ?a) (closed ?a) (sharing ?a) (sharing ?b) (stuck ?a)))
  ; extract(A,ring,C) of a ring only A holds
  (:action extract
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg)
    :precondition (and (other ?a ?b) (in-hand ?a ?r) (not (in-hand ?b ?r)) (on ?r ?p))
    :effect (and (not (on ?r ?p)) (not (occupied ?p)) (loose ?r) (not (stuck ?a))))
  ; extract(A,ring,C) of a ring both arms hold
  (:action extract-shared
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg)
    :precondition (and (other ?a ?b) (in-hand ?a ?r) (in-hand ?b ?r) (on ?r ?p))
    :effect (and (not (on ?r ?p)) (not (occupied ?p)) (loose ?r) (not (stuck ?a)) (not (stuck ?b))))
  ; release(A) onto a free peg
  (:action release-place
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg ?l - loc)
    :precondition (and (other ?a ?b) (closed ?a) (in-hand ?a ?r) (not (in-hand ?b ?r)) (at ?a ?l) (pegloc ?p ?l)
                       (not (occupied ?p)) (loose ?r))
    :effect (and (not (in-hand ?a ?r)) (not (holding ?a)) (not (closed ?a)) (on ?r ?p) (occupied ?p) (not (loose ?r))))
  ; release(A) of a ring sitting on a peg that only A holds: it stays there
  (:action release-in-place
    :parameters (?a - arm ?b - arm ?r - ring ?p - peg)
    :precondition (and (other ?a ?b) (closed ?a) (in-hand ?a ?r) (not (in-hand ?b ?r)) (on ?r ?p))
    :effect (and (not (in-hand ?a ?r)) (not (holding ?a)) (not (closed ?a)) (not (stuck ?a))))
  ; release(A) of a ring the other arm also holds (end of a hand-over or take-over)
  (:action release-handover
    :parameters (?a - arm ?b - arm ?r - ring)
    :precondition (and (other ?a ?b) (closed ?a) (in-hand ?a ?r) (in-hand ?b ?r))
    :effect (and (not (in-hand ?a ?r)) (not (holding ?a)) (not (closed ?a)) (not (sharing ?a)) (not (sharing ?b))
                 (not (stuck ?a))))
  ; release(A) of an empty closed gripper
  (:action release-empty
    :parameters (?a - arm)
    :precondition (and (closed ?a) (not (holding ?a)))
    :effect (not (closed ?a))))
