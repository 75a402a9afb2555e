set terminal pngcairo size 1200,900 font ',10' noenhanced
set output 'accuracy_free.png'
set datafile missing 'nan'
set logscale xy
set grid
set key bottom right
set multiplot layout 2,2 title "free: free rotation, uniformly random orientations, as many samples, ~1 deg non-orthogonality (RMSE vs noise per sample; bounds dashed)"
set xlabel 'noise per sample (uT)'
set ylabel 'offset RMSE (nT)'
plot 'accuracy_free.dat' index 0 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 1 title 'ellipsoid', 'accuracy_free.dat' index 1 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 2 title 'fit_triangular', 'accuracy_free.dat' index 2 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 3 title 'fit_symmetric', 'accuracy_free.dat' index 3 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 4 title 'fit_bootstrap', 'accuracy_free.dat' index 4 using 1:($2>0?$2:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only'
set xlabel 'noise per sample (uT)'
set ylabel 'sensitivity RMSE (ppm)'
plot 'accuracy_free.dat' index 0 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 1 title 'ellipsoid', 'accuracy_free.dat' index 1 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 2 title 'fit_triangular', 'accuracy_free.dat' index 2 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 3 title 'fit_symmetric', 'accuracy_free.dat' index 3 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 4 title 'fit_bootstrap', 'accuracy_free.dat' index 4 using 1:($3>0?$3:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only'
set xlabel 'noise per sample (uT)'
set ylabel 'non-orthogonality RMSE (urad)'
plot 'accuracy_free.dat' index 0 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 1 title 'ellipsoid', 'accuracy_free.dat' index 1 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 2 title 'fit_triangular', 'accuracy_free.dat' index 2 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 3 title 'fit_symmetric', 'accuracy_free.dat' index 3 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 4 title 'fit_bootstrap', 'accuracy_free.dat' index 4 using 1:($4>0?$4:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only'
set xlabel 'noise per sample (uT)'
set ylabel 'heading RMS error (deg)'
plot 'accuracy_free.dat' index 0 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 1 title 'ellipsoid', 'accuracy_free.dat' index 0 using 1:($6>0?$6:1/0) with linespoints dt 2 lw 1 lt 1 title 'ellipsoid, gauge removed', 'accuracy_free.dat' index 1 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 2 title 'fit_triangular', 'accuracy_free.dat' index 1 using 1:($6>0?$6:1/0) with linespoints dt 2 lw 1 lt 2 title 'fit_triangular, gauge removed', 'accuracy_free.dat' index 2 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 3 title 'fit_symmetric', 'accuracy_free.dat' index 2 using 1:($6>0?$6:1/0) with linespoints dt 2 lw 1 lt 3 title 'fit_symmetric, gauge removed', 'accuracy_free.dat' index 3 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 4 title 'fit_bootstrap', 'accuracy_free.dat' index 3 using 1:($6>0?$6:1/0) with linespoints dt 2 lw 1 lt 4 title 'fit_bootstrap, gauge removed'
unset multiplot
