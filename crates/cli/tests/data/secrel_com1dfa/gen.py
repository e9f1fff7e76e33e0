import numpy as np, shapefile, os, sys
# gen.py ROOT SEC(0|1) [OFF]  OFF: shift secondary polygon edges by OFF m (0 = on cell centres)
root = sys.argv[1]; sec = int(sys.argv[2]); off = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
csz = 5.0
L, W = 700.0, 200.0
nx, ny = int(L/csz)+1, int(W/csz)+1
xll, yll = 10000.0, 20000.0
x = np.arange(nx)*csz
t = np.tan(np.radians(35))
x1, x2 = 300.0, 400.0
z = np.where(x <= x1, -t*x, -t*x1 - t*(x-x1) + t*(x-x1)**2/(2*(x2-x1)))
zflat = -t*x1 - t*(x2-x1) + t*(x2-x1)/2
z = np.where(x > x2, zflat, z)
z = z - zflat + 1000.0
Z = np.tile(z, (ny, 1))
os.makedirs(f'{root}/Inputs/REL', exist_ok=True)
with open(f'{root}/Inputs/dem.asc', 'w') as f:
    f.write(f'ncols {nx}\nnrows {ny}\nxllcenter {xll}\nyllcenter {yll}\ncellsize {csz}\nNODATA_value -9999\n')
    for row in Z[::-1]:
        f.write(' '.join('%.4f' % v for v in row) + '\n')
def rect(path, name, th, x0, x1r, y0, y1):
    w = shapefile.Writer(path, shapeType=shapefile.POLYGON)
    w.field('Name', 'C', 20); w.field('thickness', 'N', 10, 3)
    w.poly([[(xll+x0, yll+y0), (xll+x0, yll+y1), (xll+x1r, yll+y1), (xll+x1r, yll+y0), (xll+x0, yll+y0)]])
    w.record(name, th); w.close()
rect(f'{root}/Inputs/REL/rel', 'rel', 1.0, 20, 100, 60, 140)
if sec:
    os.makedirs(f'{root}/Inputs/SECREL', exist_ok=True)
    rect(f'{root}/Inputs/SECREL/secrel', 'sec', 0.8, 180 + off, 260 - off, 40 + off, 160 - off)
