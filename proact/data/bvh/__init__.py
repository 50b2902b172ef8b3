"""BVH motion files: the clip (:mod:`.clip`), reading (:mod:`.parse`), writing (:mod:`.write`),
resampling, unit/up-axis conversion and the MotionFormat bridge (:mod:`.convert`).

Supported: one ROOT, any number of JOINTs, End Sites (named ``End Site LeftToe_End`` too, as
some exporters write them; the name is not kept), 0-6 channels per joint in any order
(``Xposition Yposition Zposition`` and ``Xrotation Yrotation Zrotation``, in any letter case:
``ZPosition`` and ``xrotation`` are read as ``Zposition`` and ``Xrotation``; angles in
degrees), one frame per line. Rotation channels compose intrinsically in channel order:
``Zrotation Xrotation Yrotation`` is ``R = Rz @ Rx @ Ry``.

Limits, checked before anything is allocated: a frame time in ``(0, MAX_FRAME_TIME]`` seconds
and at most ``MAX_FRAMES`` frames, declared or produced by :func:`.convert.resample`. A file with
``Frames: 0`` parses (its hierarchy is useful on its own), but every step that needs motion
(:func:`.convert.resample`, :func:`.convert.bvh_to_vectors`, retargeting, rendering) refuses it through
:meth:`.clip.BVHMotion.require_frames`. A hierarchy-only file (no MOTION section) is read with
:func:`.parse.read_bvh_hierarchy`.

Translation channels *replace* the corresponding OFFSET component of their joint (the
common reading in motion-capture tools); a ROOT without translation channels stays at its
OFFSET.

Every problem with a file raises :class:`proact.errors.BVHError` naming the file and, for
text problems, the line. Frames are kept in file units (usually centimetres and degrees);
:func:`.convert.bvh_to_vectors` converts to the metres/radians exp-map vectors of
:class:`proact.motion.representation.MotionFormat`.
"""
