set terminal pngcairo size 1200,900 font ',10' noenhanced
set output 'accuracy_seed.png'
set datafile missing 'nan'
set logscale xy
set grid
set key bottom right
set multiplot layout 2,2 title "seed: 3 x 360 deg, axis east-west, orthogonal sensor (RMSE vs noise per sample; bounds dashed)"
set xlabel 'noise per sample (uT)'
set ylabel 'offset RMSE (nT)'
plot 'accuracy_seed.dat' index 0 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 1 title 'literal', 'accuracy_seed.dat' index 1 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 2 title 'sine_fit', 'accuracy_seed.dat' index 2 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 3 title 'ellipsoid', 'accuracy_seed.dat' index 3 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 4 title 'fit_triangular', 'accuracy_seed.dat' index 4 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 5 title 'fit_symmetric', 'accuracy_seed.dat' index 5 using 1:($2>0?$2:1/0) with linespoints lw 2 lt 6 title 'turntable', 'accuracy_seed.dat' index 6 using 1:($2>0?$2:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only', 'accuracy_seed.dat' index 7 using 1:($2>0?$2:1/0) with lines dt 3 lw 2 lc rgb 'black' title 'bound_known_angle'
set xlabel 'noise per sample (uT)'
set ylabel 'sensitivity RMSE (ppm)'
plot 'accuracy_seed.dat' index 0 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 1 title 'literal', 'accuracy_seed.dat' index 1 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 2 title 'sine_fit', 'accuracy_seed.dat' index 2 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 3 title 'ellipsoid', 'accuracy_seed.dat' index 3 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 4 title 'fit_triangular', 'accuracy_seed.dat' index 4 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 5 title 'fit_symmetric', 'accuracy_seed.dat' index 5 using 1:($3>0?$3:1/0) with linespoints lw 2 lt 6 title 'turntable', 'accuracy_seed.dat' index 6 using 1:($3>0?$3:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only', 'accuracy_seed.dat' index 7 using 1:($3>0?$3:1/0) with lines dt 3 lw 2 lc rgb 'black' title 'bound_known_angle'
set xlabel 'noise per sample (uT)'
set ylabel 'non-orthogonality RMSE (urad)'
plot 'accuracy_seed.dat' index 0 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 1 title 'literal', 'accuracy_seed.dat' index 1 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 2 title 'sine_fit', 'accuracy_seed.dat' index 2 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 3 title 'ellipsoid', 'accuracy_seed.dat' index 3 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 4 title 'fit_triangular', 'accuracy_seed.dat' index 4 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 5 title 'fit_symmetric', 'accuracy_seed.dat' index 5 using 1:($4>0?$4:1/0) with linespoints lw 2 lt 6 title 'turntable', 'accuracy_seed.dat' index 6 using 1:($4>0?$4:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only', 'accuracy_seed.dat' index 7 using 1:($4>0?$4:1/0) with lines dt 3 lw 2 lc rgb 'black' title 'bound_known_angle'
set xlabel 'noise per sample (uT)'
set ylabel 'heading RMS error (deg)'
plot 'accuracy_seed.dat' index 0 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 1 title 'literal', 'accuracy_seed.dat' index 1 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 2 title 'sine_fit', 'accuracy_seed.dat' index 2 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 3 title 'ellipsoid', 'accuracy_seed.dat' index 2 using 1:($6>0?$6:1/0) with linespoints dt 2 lw 1 lt 3 title 'ellipsoid, gauge removed', 'accuracy_seed.dat' index 3 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 4 title 'fit_triangular', 'accuracy_seed.dat' index 3 using 1:($6>0?$6:1/0) with linespoints dt 2 lw 1 lt 4 title 'fit_triangular, gauge removed', 'accuracy_seed.dat' index 4 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 5 title 'fit_symmetric', 'accuracy_seed.dat' index 4 using 1:($6>0?$6:1/0) with linespoints dt 2 lw 1 lt 5 title 'fit_symmetric, gauge removed', 'accuracy_seed.dat' index 5 using 1:($5>0?$5:1/0) with linespoints lw 2 lt 6 title 'turntable'
unset multiplot
