# Compares two trees.csv files (sylva's tree list: tree_id,x_m,y_m,z_m,dbh_m,...): every tree of
# the first (the reference) must have a tree of the second within pos metres, with DBH within dbh
# metres where both have one, and the counts may differ by at most slack. Prints the worst
# differences; exits 1 when a tolerance is broken.
#   awk -F, -v pos=0.05 -v dbh=0.01 -v slack=1 -f compare_trees.awk REF.csv OTHER.csv
FNR == 1 { next }
FILENAME == ARGV[1] { n++; rx[n] = $2; ry[n] = $3; rd[n] = $5; next }
{ m++; x[m] = $2; y[m] = $3; d[m] = $5 }
END {
  if (n == 0) { print "FAIL: the reference lists no tree"; exit 1 }
  worst_pos = 0; worst_dbh = 0; bad = 0
  for (i = 1; i <= n; i++) {
    best = 1e9; bj = 0
    for (j = 1; j <= m; j++) {
      dd = sqrt((x[j] - rx[i]) ^ 2 + (y[j] - ry[i]) ^ 2)
      if (dd < best) { best = dd; bj = j }
    }
    if (best > worst_pos) worst_pos = best
    if (best > pos) {
      printf "  reference tree at (%s, %s): nearest other tree %.3f m away\n", rx[i], ry[i], best
      bad++
      continue
    }
    if (rd[i] != "" && d[bj] != "") {
      e = rd[i] - d[bj]; if (e < 0) e = -e
      if (e > worst_dbh) worst_dbh = e
      if (e > dbh) { printf "  tree at (%s, %s): DBH %s vs %s\n", rx[i], ry[i], rd[i], d[bj]; bad++ }
    }
  }
  printf "trees: reference %d, other %d; worst position %.4f m, worst DBH %.4f m\n", n, m, worst_pos, worst_dbh
  if (m - n > slack || n - m > slack) { print "FAIL: tree counts differ by more than " slack; exit 1 }
  if (bad > 0) { print "FAIL: " bad " trees outside the tolerance"; exit 1 }
}
