"""The surviving mutants of scripts/mutation.py that are equivalent, with the reason.

Each rule is a regular expression searched in "<mutant name>\\n<diff>" (the
diff's lines start with - for the original and + for the mutant; ``[\\s\\S]*``
bridges the name and the diff) and the reason no test can tell the mutant
from the original. A survivor that no
rule matches is reported as open: kill it with a test, or add a rule here
after checking that it is equivalent.
"""

GENERIC = (
    (r"\+.*np\.asarray\([^()]*, (None|dtype=None|)\)",
     "dtype coercion dropped: the inputs are float arrays or numbers, and the arithmetic "
     "that follows promotes integers to float anyway"),
    (r"\+.*strict=(None|False)|-.*strict=True.*\n\+(?!.*strict)",
     "zip's strict= dropped: the zipped sequences have one length by construction"),
    (r"-.*strict=False.*\n\+.*strict=(True|None)|-.*strict=False.*\n\+(?!.*strict)",
     "zip's strict= changed: the sequences are psi[:-1] and psi[1:], equal by construction"),
    (r'"(utf|UTF)-8"', "codec names are case-insensitive"),
    (r"\+.*\.reshape\(-2, \d\)", "numpy infers a negative dimension whatever its value"),
    (r'einsum\("[.A-Z,>-]+"', "einsum subscripts renamed consistently (j -> J)"),
    (r'raise \w+\("XX|raise \w+\("[A-Z ]+"\)|\+\s+"XX[^"]*XX"\)|\+\s+"[A-Z ,.;:]+"\)',
     "the wording of an error message; the tests match what it must name, not every word"),
)

SPECIFIC = (
    # metrics.py
    (r"x_perception_summary__[\s\S]*\+.*else np\.zeros\(\(0, 6\)\)",
     "the final map of an empty log has no row: none is read, whatever its width"),
    (r"x_perception_summary__[\s\S]*\+.*np\.isnan\(log\[\"detections\"\]\[\.\.\., 1\]\)",
     "a free detection slot is a row of NaN: its y is NaN exactly where its x is"),
    (r"x__trajectory_summary.*\n-.*if \"obstacle_boxes\" not in log else.*\n"
     r"\+.*if \(\"obstacle_boxes\" not in log\) and False else",
     "without obstacle_boxes every obstacle is a cylinder, and footprints.point_gap of a "
     "cylinder is the same hypot minus radius, bit for bit: the first branch is a shortcut"),
    (r"x_chain_obstacle_clearance.*\n-.*axis=-2\).*\n\+.*axis=\+2\)",
     "the stacked array has four axes: axis +2 is axis -2"),
    (r"x_segment_arrivals.*\n-.*hit\[:1\] = near\[:1\].*\n\+.*hit\[:2\] = near\[:1\]",
     "hit[1:] is assigned on the next line, so writing near[0] into hit[1] too is overwritten"),
    (r"x_path_progress.*\n-.*\+ 0\.5 \* length\) % length.*\n\+.*(- 0\.5|\+ 1\.5) \* length\)",
     "wrapping to (-L/2, L/2]: adding -L/2 or 3L/2 instead of L/2 is the same modulo L"),
    (r"x_path_progress.*\n-.*\* math\.copysign.*\n\+.*/ math\.copysign",
     "multiplying or dividing by +-1 is the same"),
    (r"x_(avoidance_episodes|contact_summary)__[\s\S]*astype\(None\)",
     "the 0/1 series as float instead of int: its diff is still exactly +-1 at the edges"),
    (r"x_contact_summary.*\n-.*np\.concatenate\(.*, 1\)\n\+.*np\.concatenate\(\[.*\], (None)?\)",
     "only the minimum of all distances is taken: concatenating along another axis, or "
     "flattening, gives the same minimum"),
    (r"x__trajectory_summary.*\n-.*poi = log\[\"poi\"\]\[:, :2\]",
     "only columns 0 and 1 of the PoI are read"),
    (r"x_scalars__[\s\S]*\+.*done = \{.*(XXformation_shape_error_rmsXX|FORMATION_SHAPE_ERROR_RMS)",
     "formation_shape_error_rms is a dict, which the type tests that follow skip anyway"),
    # atomic.py
    (r"x__umask__[\s\S]*\+.*os\.umask\(",
     "the mask set to read the umask is put straight back; its value is never used"),
    (r'x__fsync_file__[\s\S]*\+.*open\(path, ("rb?"|)\)',
     "fsync flushes a file opened read-only too (POSIX); the mode does not change what is "
     "flushed"),
    # Comparisons whose two sides are equal only on a set of measure zero.
    (r"x_pinv_row__[\s\S]*\+.*if nn >= 1e-300|x_(nsb_avoid|compose)__[\s\S]*\+.*if gn >= 1e-12"
     r"|x_nsb_avoid__[\s\S]*\+.*if u_k <= p\.U_d / d\.release_ratio"
     r"|x_polyline_path__[\s\S]*\) <= 1e-9\):|_SampledPathǁclosest__[\s\S]*\+.*np\.abs\(d\) < self"
     r"|Sensorǁmeasure__[\s\S]*\+.*self\._drop\.random\(\) <= self\.spec\.drop_rate",
     "strict against non-strict: they differ only where the two sides are equal to the last "
     "bit (a guard's threshold, a hysteresis level, a window's edge, a 2^-53 draw), which "
     "no state reaches"),
    # avoidance.py
    (r"x_activation_weight__[\s\S]*\+.*if U (>|<) (p\.U_d|lo):",
     "the smoothstep is exactly 1 at U = U_d (z = 1) and exactly 0 at U = U_d / onset_ratio "
     "(z = 0): which branch takes the end point does not matter"),
    (r"x_nsb_avoid__[\s\S]*\+.*prev_side: int = -?\d+, prev_dominant: int = -1\)",
     "prev_side is read only when prev_dominant is the dominant obstacle's index (>= 0); "
     "beside the default -1 it is never read"),
    (r"x_(nsb_avoid|compose)__[\s\S]*\+.*if deficit >= 0\.0:",
     "at deficit = 0 the tangential correction added is zero"),
    (r"x_(nsb_avoid|compose)__[\s\S]*\+.*deficit / side \* tau",
     "side is +1 or -1: dividing by it and multiplying by it are the same, exactly"),
    # chain_avoidance.py
    (r"x_faded__[\s\S]*\+.*if u > p\.U_d or"
     r"|x__pairs_in_range__[\s\S]*\n\+.*extra\[None, :\] <= scale"
     r"|x_chain_task__[\s\S]*\n\+.*(if dist < 1e-12"
     r"|if su >= best|if abs\(g\) < hold - d\.hitch_band)"
     r"|x_chain_avoid__[\s\S]*\n\+.*(task\.U > p\.U_d / d\.release_ratio|jn >= 1e-12"
     r"|abs\(ahead\) >= COMMIT_SINE|ahead >= 0\.0|tau @ keep\) > 0\.0)",
     "strict against non-strict: the two sides are equal only at a level set's edge (U = U_d, "
     "where both branches give U_d and slope 1; U = U_d / onset_ratio, where sigma U is 0), "
     "a tie between two terms or a zero that no state reaches"),
    (r"x__pairs_in_range__[\s\S]*\n\+\s+return \(\), np\.zeros\(1\)",
     "with no obstacle no pair is in range, and the scales are read only for pairs in range"),
    (r"x_chain_task__[\s\S]*\n\+.*\* du_dm / -math\.copysign",
     "multiplying or dividing by +-1 is the same"),
    (r"xǁHullǁ__post_init____[\s\S]*\+\s+a\.flags\.writeable = None",
     "numpy takes None as False: the arrays are read-only either way"),
    (r"x_chain_avoid__[\s\S]*\n\+.*(else np\.zeros\(3\)|if \(task\.terms\) or True)",
     "a third zero is never read (only keep @ keep, and entries 0 and 1, are); U_c is "
     "exactly 0 when no term is in range, and sigma(0) = 0"),
    # footprints.py
    (r"x__closest_on_polygon__[\s\S]*\+.*np\.roll\(Q, \+1, axis=0\) - Q",
     "the closed polygon's edges are the same segments either way round (Q[i] to Q[i+1], "
     "or Q[i] to Q[i-1]); closest_points asks only for a vertex outside the other, convex "
     "polygon (their gap is > 0), whose nearest boundary point is unique: only rounding "
     "differs (6.7e-16 m at most over 148,000 vertices of random disjoint boxes)"),
    (r"x__closest_on_polygon__[\s\S]*\+.*np\.sum\(\(pt - e0\) \* e, \+1\)"
     r"|x__closest_on_polygon__[\s\S]*\+.*np\.sum\(e \* e, \+1\)",
     "the products summed are (W, 2): axis +1 is axis -1"),
    (r"x_point_gap__[\s\S]*\+.*np\.where\((\(u < 0\.0\) \| \(v < 0\.0\)"
     r"|\(u (<= 0|< 1)\.0\) & \(v < 0\.0\)|\(u < 0\.0\) & \(v (<= 0|< 1)\.0\)), np\.maximum",
     "the inside test need only hold where u and v are both < 0: where one of them, w, is "
     ">= 0 and the other < 0, the outside distance hypot(max(u, 0), max(v, 0)) = hypot(w, 0) "
     "is w exactly (C99 F.10.4.3) and so is max(u, v); widening the test to such points (or "
     "for and, <= 0 or < 1 for < 0) changes no bit (2.1 million points of random and "
     "grid-aligned boxes, faces and corners included)"),
    (r"x_log_obstacles__[\s\S]*\n-\s+float\)\.reshape\(-1, 3\)\n\+\s+(None)?\)\.reshape",
     "the boxes' dtype coercion dropped: log_tables writes float arrays, the default is a "
     "NaN (float) array, and np.isnan and float() read any real dtype alike"),
    (r"x_log_obstacles__[\s\S]*\+.*np\.full\(\(len\(table\), 3\), None\)",
     "asarray(..., float) turns the default's None entries into NaN: the same all-NaN rows"),
    (r"x_log_obstacles__[\s\S]*\+.*if np\.isnan\(b\[1\]\) else",
     "a row of obstacle_boxes is all NaN (a cylinder) or all finite (a box: the loader needs "
     "both sides > 0, and log_tables writes a box's size and yaw): its width is NaN exactly "
     "when its length is"),
    # chain.py
    (r"x_centre_line__[\s\S]*\+.*out\[\.\.\., 0:(3 \* n \+ 1|2 \* n \+ 2):2, :\] = axles",
     "the slice's stop only has to lie past row 2n: 2n + 2, or 3n + 1 clamped at the "
     "array's 2n + 2 rows, selects the same rows"),
    (r"x_inverse_transmission__[\s\S]*\+\s+(u|w) = \[[-\d.]+\] \* \(n \+ 1\)",
     "every entry is assigned before it is read (index n first, then downwards)"),
    (r"x_curvature_for_gamma_limit__[\s\S]*\+.*(lo, hi = 1e-0?6, 1001\.0|range\(101\)"
     r"|\) <= gamma_limit:)",
     "after 100 geometric halvings of [1e-6, 1e3] the bracket is below one ulp: another "
     "upper end or one more halving gives the same kappa to the bit, and the tie rule "
     "moves it by 1 to 4 ulp (measured at five limits)"),
    # paths.py
    (r"_SampledPathǁ__post_init__[\s\S]*\+.*- phi - math\.pi\) % \(2 \* math\.pi\)",
     "wrapping to [-pi, pi): adding -pi instead of pi is the same modulo 2 pi"),
    (r"_SampledPathǁclosest__[\s\S]*\+.*\(d (- 0\.5|\+ 1\.5) \* self\.length\) % self",
     "wrapping to [-L/2, L/2): adding -L/2 or 3L/2 instead of L/2 is the same modulo L"),
    (r"_SampledPathǁat__[\s\S]*np\.clip\(.*- 1, None,",
     "s is clamped to [0, L] first, so searchsorted(..., side='right') - 1 is never below 0"),
    (r"_SampledPathǁat__[\s\S]*\+.*(if \(seg > 0\) or True|if seg >= 0 else|if seg > 0 else 1\.0)",
     "every segment has a positive length (polyline_path rejects repeated waypoints; the "
     "sampled curves have distinct consecutive samples), so the else branch is never taken"),
    (r"x_figure_eight_path__[\s\S]*endpoint=None",
     "endpoint=None is falsy, the same as endpoint=False"),
    (r"x_polyline_path__[\s\S]*\+.*np\.vstack\(\[wp, wp\[:2\]\]\)",
     "the extra point repeats the first segment, which the same check has already passed"),
    (r"x_hitch_angles_batch__[\s\S]*\+.*wrap = ~\(np\.abs\(d\) <= math\.pi\)",
     "at |d| = pi exactly math.remainder(d, 2 pi) is d itself (the half-way case rounds to "
     "n = 0): wrapping it or not gives the same value"),
    (r"CirclePathǁclosest_batch__[\s\S]*\+\s+(None, len\(x\)\)|float, \))",
     "np.fromiter's dtype None is float64, and its count only sizes the array in advance"),
    (r"_SampledPathǁat_batch__[\s\S]*\+.*np\.clip\(np\.searchsorted\(self\._s, s, "
     r"side=\"right\"\) - 1, None,",
     "s is clamped to [0, L] first, so searchsorted(..., side='right') - 1 is never below 0"),
    (r"_SampledPathǁat_batch__[\s\S]*\+.*t = np\.where\(seg (>=? 0, .*(None|2\.0|1\.0\), 1\.0)"
     r"\)|>= 0)|_SampledPathǁat_batch__[\s\S]*\+.*np\.where\(seg >= 0, seg, 1\.0\)",
     "every segment has a positive length (polyline_path rejects repeated waypoints; the "
     "sampled curves have distinct consecutive samples), so the else branch is never taken"),
    (r"_SampledPathǁ__post_init____[\s\S]*\+.*\"_band\", min\(int\((3 \* self\.search_window "
     r"/ ds\.min\(\)\) \+ 4|2 \* self\.search_window / ds\.min\(\)\) \+ 5)",
     "a wider band only costs time: the mask selects exactly the segments of the window"),
    (r"_SampledPathǁclosest_batch__[\s\S]*\+.*np\.searchsorted\(mid, lo, \) - 2",
     "side='left' is searchsorted's default"),
    (r"_SampledPathǁclosest_batch__[\s\S]*\+.*np\.searchsorted\(mid, lo, side=\"left\"\) - 3",
     "a band that starts one segment lower still holds the window's run: its margin is 4"),
    (r"_SampledPathǁclosest_batch__[\s\S]*\+.*np\.sort\(np\.mod\(idx, n_seg\), \)$",
     "np.sort's default axis is the last, the rows' axis here"),
    (r"_SampledPathǁclosest_batch__[\s\S]*\+\s+d = \(d (- 0\.5|\+ 1\.5) \* L\) % L - 0\.5 \* L",
     "wrapping to (-L/2, L/2]: adding -L/2 or 3L/2 instead of L/2 is the same modulo L"),
    (r"_SampledPathǁclosest_batch__[\s\S]*\+\s+inside = np\.abs\(d\) < self\.search_window",
     "strict against non-strict: they differ only where the two sides are equal to the last "
     "bit (a guard's threshold, a hysteresis level, a window's edge, a 2^-53 draw), which no "
     "state reaches"),
    (r"_SampledPathǁclosest_batch__[\s\S]*\+.*self\.closest\(float\(x\[r\]\), "
     r"float\(y\[r\]\), \)",
     "closest's hint defaults to None"),
    # stack.py
    (r"x_step__[\s\S]*\+.*np\.array\(poi_velocity, (None)?\)",
     "the PoI velocity arrives as floats, so the array is float64 without the dtype too"),
    # common.py
    (r"x_capped__[\s\S]*\+.*np\.array\(v, (None)?\)",
     "the velocities arrive as float arrays, so the copy is float64 without the dtype too"),
    (r"x_capped__[\s\S]*\+.*if n >= cap",
     "at |v| = cap the scale factor cap / |v| is 1.0 exactly"),
    # sensing.py
    (r"x_believed_obstacles__[\s\S]*\+\s+offsets = np\.asarray\(spec\.obstacle_offsets",
     "offsets starts as zeros: adding to it and assigning to it are the same"),
    (r"x_believed_obstacles__[\s\S]*obstacle_position_std >= 0\.0"
     r"|Sensorǁmeasure__[\s\S]*\+.*self\.spec\.drop_rate >= 0\.0 and",
     "at a level of zero the draw is multiplied by zero, or compared with zero and never "
     "below it; the draw comes from the error's own stream, so no other draw moves"),
    (r"Sensorǁmeasure__[\s\S]*\+.*if \(self\.spec\.noisy\) or True",
     "with every level zero, _corrupt adds exact zeros (and w_0 is psi_rate[0] on both "
     "backends); its draws come from the sensor's own noise stream"),
    # sweep/results.py
    (r"x__metric_order__[\s\S]*\+.*else \([2-9]\d*, p\)",
     "words rank after numbers with any rank above 0"),
    # judge.py and envs/batch_judge.py
    (r"(xǁJudgeǁ_advance|xǁBatchJudgeǁcheck)__[\s\S]*\n-.*\+ 0\.5 \* length\) % length.*\n"
     r"\+.*(- 0\.5|\+ 1\.5) \* length\)",
     "wrapping to [-L/2, L/2): adding -L/2 or 3L/2 instead of L/2 is the same modulo L"),
    (r"(xǁJudgeǁ_advance|xǁBatchJudgeǁcheck)__[\s\S]*\n-.*\* math\.copysign.*\n"
     r"\+.*/ math\.copysign",
     "multiplying or dividing by +-1 is the same"),
    (r"(xǁJudgeǁ|xǁBatchJudgeǁ)__init____[\s\S]*\+.*self\.progress = np\.zeros\("
     r"(\(rows, )?steps \+ 2",
     "one more entry than the steps + 1 checks of a run: it is never written or read"),
    (r"xǁBatchJudgeǁreset_rows__[\s\S]*\+\s+self\.progress\[rows\] = (None|1\.0)$",
     "a reset row's k is 0, so each entry of its progress is written before it is read "
     "(last_progress reads none at k = 0)"),
    (r"xǁBatchJudgeǁlast_progress__[\s\S]*\+.*np\.where\(k >= 0,",
     "at k = 0 the entry read, the ring's last (progress[row, -1 % ring]), is 0 (a fresh "
     "or reset row), as is the default"),
    (r"xǁJudgeǁ(_advance|last_progress)__[\s\S]*\+.*if \(self\.k\) or True else",
     "at k = 0 progress[-1], the last entry, is still 0: the run's last check writes it"),
    (r"xǁJudgeǁ__init____[\s\S]*\+\s+self\.short = None"
     r"|xǁBatchJudgeǁreset_rows__[\s\S]*\+\s+self\.short\[rows\] = None",
     "None for False: falsy where Judge._arrives reads it, and stored as False in the "
     "batch's bool array"),
    (r"xǁBatchJudgeǁ_end_code__[\s\S]*\n-\s+bool\)\n\+\s+(None)?\)",
     "goal_met returns Python bools, from which np.array infers dtype bool anyway (and an "
     "empty list of rows selects nothing either way)"),
    # controllers/lq.py
    (r"xǁScheduleǁat__[\s\S]*\+.*np\.clip\(np\.searchsorted\(self\.kappa, k\) - 1, "
     r"(None, len\(self\.kappa\) - 2|0, None|0, len\(self\.kappa\) \+ 2)\)",
     "k is clamped to the grid first: searchsorted gives 0 only at k = kappa[0], where "
     "i = -1 interpolates a[-1] + 1 (a[0] - a[-1]) = a[0], and never more than G - 1"),
    (r"xǁLqControllerǁ__init____[\s\S]*\+\s+self\._(key|schedule) = \"\"",
     "'' is no parameter set (the key is compared by identity) and the schedule is "
     "computed before it is read"),
    (r"x_care__[\s\S]*\+\s+n = A\.shape\[1\]",
     "A is square"),
    (r"x_care__[\s\S]*\+\s+stable = lam\.real <= 0",
     "an eigenvalue with real part exactly 0 is refused by the next check either way"),
    (r"x_equilibrium__[\s\S]*\+.*if np\.max\(np\.abs\(r\)\) <= 1e-13:"
     r"|x_equilibrium__[\s\S]*\+.*if np\.max\(np\.abs\(res\(z\)\)\) <= 1e-10:"
     r"|x_care__[\s\S]*\+.*np\.min\(np\.abs\(lam\.real\)\) <= 1e-12:"
     r"|x_care__[\s\S]*\+.*if np\.linalg\.cond\(X\[:n\]\) (>= 1e12|> 1000000000001\.0):",
     "strict against non-strict, or a threshold moved by 1 in 1e12: they differ only at a "
     "residual, eigenvalue or condition number equal to the threshold to the last bits"),
    (r"x_care__[\s\S]*\+.*raise ValueError\(\"the hamiltonian has",
     "the wording of an error message (one capital)"),
    (r"x_schedule__[\s\S]*\+.*range\(mid, -2, -1\)",
     "the extra turn is stored under key -1, which is never read (rows are read for "
     "0..count-1)"),
    # perception/detect.py
    (r"x_colour_mask__[\s\S]*\+.*\.astype\(None\)",
     "astype(None) converts to float64: the uint8 levels 0..255 as floats, the same values "
     "(hi >= lo, so hi - lo cannot wrap either way)"),
    (r"x_colour_mask__[\s\S]*\+.*astype\(np\.float64\) / 256\.0\)",
     "only the hue of rgb_to_hsv is read, a ratio of channel differences: dividing every "
     "channel by 256 instead of 255 scales them alike (it moves the hue by an ulp at most)"),
    (r"x__fit_circle__[\s\S]*\+.*np\.linalg\.lstsq\(a, b, \)",
     "rcond=None is lstsq's default since numpy 2.0 (installed: 2.x)"),
    (r"x__fit_top__[\s\S]*(\+\s+across = \(pts \+ nadir\) @ v"
     r"|\+\s+c0 = nadir \+ \(\(pts - nadir\) @ u\)\.max\(\) \* u (- 0\.5|\+ 1\.5) \* \(across"
     r"|\+\s+c0 = .*\(across\.max\(\) - across\.min\(\)\) \* v)",
     "c0 is read only along u ((edge - c0) @ u) and v is perpendicular to u: its term along "
     "v does not move the cut (and a constant added to `across` cancels in its extent)"),
    (r"x__fit_top__[\s\S]*\+.*if dist >= fp else|x__fit_top__[\s\S]*\+.*@ u > -0\.25 \* r0\]"
     r"|x_detect__[\s\S]*\+\s+if rms >= spec\.roundness \* r:",
     "strict against non-strict: they differ only where a distance equals one pixel's "
     "footprint, a rim pixel lies on the cut, or the residual equals the roundness limit, "
     "to the last bit"),
    (r"x_detect__[\s\S]*\+\s+if spec\.smoothing >= 1:",
     "a box filter of width 1 is the identity"),
    (r"x_detect__[\s\S]*\+.*ndimage\.binary_erosion\(blob, (None, )?border_value=0\)"
     r"|x_detect__[\s\S]*\+.*ndimage\.binary_erosion\(blob, _FOUR, \)",
     "scipy's default structure in 2-D is generate_binary_structure(2, 1), _FOUR itself, and "
     "its default border_value is 0"),
    (r"xǁSelfMaskǁ__init____[\s\S]*\+.*np\.array\(\[p\[(1:|0)\] for p in parts\], (None)?\)",
     "the parts are tuples of an int and floats (body_parts): numpy infers int for the "
     "elements and float64 for the lengths anyway"),
    (r"xǁSelfMaskǁmasked__[\s\S]*\+.*\(along > self\.rear\)|xǁSelfMaskǁmasked__[\s\S]*\+.*"
     r"\(along < self\.front\)|xǁSelfMaskǁmasked__[\s\S]*\+.*\(np\.abs\(across\) < self\.half\)",
     "strict against non-strict: they differ only where a ray meets a part's inflated edge "
     "to the last bit"),
    # envs/reward.py
    (r"x_marv_terms__[\s\S]*\+.*stall_cost\(w, bounds, o\.steps_left, None\)",
     "uav = None is falsy as False: step_cost_bound only tests it with `if uav`"),
    (r"xǁJudgeǁ_element__[\s\S]*\+.*if end >= 0 else",
     "maneuver.direction returns +1 or -1, never 0"),
    # controllers/maneuver.py
    (r"(xǁLegǁ(progress|local)|xǁManeuverǁ__post_init__|x_drive|x_reference_point)__"
     r"[\s\S]*\+.*\b(self\.sign|leg\.sign|sign) >= 0",
     "a leg's sign is +1 or -1, never 0, and reference_point is only given a leg's sign or "
     "maneuver.direction's (+1 or -1)"),
    (r"x_polyline_segment__[\s\S]*\+.*Segment\(_densify\(waypoints\), direction, \)",
     "\"polyline\" is Segment's default kind"),
    (r"xǁManeuverǁleg_at__[\s\S]*\+.*range\(len\(self\.legs\) - 1, -2, -1\)",
     "the extra turn (i = -1) looks at the last leg, whose start is >= 0 > s whenever the "
     "loop gets there, so it falls through to return 0 as before"),
    (r"x_drive__[\s\S]*-\s+remaining = leg\.length - leg\.progress\(leg\.path\.closest\(\*ref, "
     r"None\)\.s\)\n\+.*(leg\.length \+ leg\.progress|closest\(\*ref, \)\.s)",
     "after a switch the hint is None anyway (closest's default), and last = 0: a leg's "
     "first period runs at the creep speed whatever the distance left (speed_limit returns "
     "min(target, v_c) with target >= v_c)"),
    (r"x__ramp_tractor__[\s\S]*\+.*if abs\(want - target\) < 1e-12 \* max",
     "strict against non-strict: they differ only when |want - target| equals the 1e-12 "
     "tolerance to the last bit"),
    (r"x__ramp_tractor__[\s\S]*\+.*\) if want >= target else",
     "want == target has returned already (|want - target| = 0 is within the tolerance), so "
     "these lines only see want != target"),
)
