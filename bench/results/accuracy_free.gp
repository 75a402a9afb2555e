set terminal pngcairo size 1200,900 font ',10' noenhanced
set output 'accuracy_free.png'
set datafile missing 'nan'
set logscale xy
set grid
set key bottom right
set multiplot layout 2,2 title "free: free rotation, uniformly random orientations, as many samples, ~1 deg non-orthogonality (RMSE vs noise per sample; bounds dashed)"
set xlabel 'noise per sample (uT)'
set ylabel 'offset RMSE (nT)'
plot 'accuracy_free.dat' index 0 using 1:($2>0?$2:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only'
set xlabel 'noise per sample (uT)'
set ylabel 'sensitivity RMSE (ppm)'
plot 'accuracy_free.dat' index 0 using 1:($3>0?$3:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only'
set xlabel 'noise per sample (uT)'
set ylabel 'non-orthogonality RMSE (urad)'
plot 'accuracy_free.dat' index 0 using 1:($4>0?$4:1/0) with lines dt 2 lw 2 lc rgb 'black' title 'bound_norm_only'
unset multiplot
