# The rows of a metrics CSV without the columns that differ between any two runs of the same
# training (it_per_s, elapsed_s), for comparing two runs' metrics with diff:
#   awk -F, -f bench/metrics_without_timing.awk metrics.csv
NR == 1 { for (i = 1; i <= NF; i++) drop[i] = ($i == "it_per_s" || $i == "elapsed_s") }
{ row = ""; for (i = 1; i <= NF; i++) if (!drop[i]) row = row $i ","; print row }
