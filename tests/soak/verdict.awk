# The soak's verdict on one backend, from its --stats file (stats=) and its samples
# ("seconds,rss_kb,cpu_ticks,simulated_seconds"): one line, PASS or FAIL, with the figures.
# Variables: rss_limit (kB), creep (late/early ratio allowed), tck (clock ticks a second),
# frame_sim (simulated seconds a frame), status (the program's exit status: an interrupted
# headless run ends with 128 + the signal, 143 for the SIGTERM that ends the soak).

# Every stats line after the header: columns 11 (outside_glass) and 12 (non_finite) stay 0.
FILENAME == stats {
    if (FNR > 1) { lines++; if ($11 != 0) outside++; if ($12 != 0) nan++ }
    next
}
FNR > 1 { n++; t[n] = $1; rss[n] = $2; cpu[n] = $3; sim[n] = $4 }

# CPU milliseconds per simulated second between samples a and b (-1: no progress).
function per_sim(a, b) {
    return sim[b] > sim[a] ? 1000 * (cpu[b] - cpu[a]) / tck / (sim[b] - sim[a]) : -1
}

END {
    if (n < 8) { print "FAIL: too few samples (" n ")"; exit }
    bad = ""
    if (status != 143) bad = bad " exit status " status " (143 expected after SIGTERM)"
    # Warm-up: the first fifth (the wax heats up, the pool breaks, buffers reach size), and
    # at least three frames drawn (the renderer allocates on the first).
    w = int(n / 5); if (w < 1) w = 1
    while (w < n && sim[w] < 3 * frame_sim) w++
    max = rss[w]
    for (i = w; i <= n; i++) if (rss[i] > max) max = rss[i]
    growth = max - rss[w]
    q = int(n / 4)
    early = per_sim(q, 2 * q)
    late = per_sim(n - q, n)
    if (outside) bad = bad " outside_glass on " outside " lines"
    if (nan) bad = bad " non_finite on " nan " lines"
    if (growth >= rss_limit) bad = bad " RSS grew " growth " kB"
    if (early <= 0 || late <= 0) bad = bad " no simulated progress"
    else if (late > creep * early) bad = bad " frame time crept"
    verdict = (bad == "") ? "PASS" : "FAIL"
    ratio = (early > 0) ? late / early : 0
    fmt = "%s %.0f simulated s (%.2f h) in %d s, %d stats lines; RSS %.1f MB after warm-up,"
    fmt = fmt " growth %+d kB; CPU per simulated s %.2f ms early, %.2f ms late (x%.2f)%s\n"
    printf fmt, verdict, sim[n], sim[n] / 3600, t[n], lines, rss[w] / 1024, growth, early,
           late, ratio, (bad == "") ? "" : ":" bad
}
