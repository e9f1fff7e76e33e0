import numpy as np, shapefile, os, sys
# gen.py ROOT MODE ; MODE: shp (two features in rel.shp + second scenario rel2.shp), one (rel.shp only), raster (REL/relth.asc)
root = sys.argv[1]; mode = sys.argv[2]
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
def P(pts): return [[(xll+a, yll+b) for a, b in pts]]
# feature A: rectangle on cell centres, 1.0 m; feature B: slanted quadrilateral off the cell centres, 1.5 m
A = [(20, 30), (20, 90), (100, 90), (100, 30), (20, 30)]
B = [(32.5, 108.0), (47.0, 172.3), (118.2, 166.0), (104.0, 111.5), (32.5, 108.0)]
if mode in ('shp', 'one'):
    w = shapefile.Writer(f'{root}/Inputs/REL/rel', shapeType=shapefile.POLYGON)
    w.field('Name', 'C', 20); w.field('thickness', 'N', 10, 3)
    w.poly(P(A)); w.record('relA', 1.0)
    w.poly(P(B)); w.record('relB', 1.5)
    w.close()
if mode == 'shp':
    # a second release scenario: one triangle, 0.7 m
    w = shapefile.Writer(f'{root}/Inputs/REL/rel2', shapeType=shapefile.POLYGON)
    w.field('Name', 'C', 20); w.field('thickness', 'N', 10, 3)
    w.poly(P([(30, 60), (60, 150), (115, 80), (30, 60)])); w.record('tri', 0.7)
    w.close()
if mode in ('raster', 'relth'):
    # thickness raster: 1.2 m at the top of the release box x 20-100, y 50-150 falling linearly to 0.6 m at its bottom
    X, Y = np.meshgrid(x, np.arange(ny)*csz)
    H = np.where((X >= 20) & (X <= 100) & (Y >= 50) & (Y <= 150), 1.2 - 0.6*(X-20)/80, 0.0)
    d = f'{root}/Inputs/REL' if mode == 'raster' else f'{root}/Inputs/RELTH'
    os.makedirs(d, exist_ok=True)
    with open(f'{d}/relth.asc', 'w') as f:
        f.write(f'ncols {nx}\nnrows {ny}\nxllcenter {xll}\nyllcenter {yll}\ncellsize {csz}\nNODATA_value -9999\n')
        for row in H[::-1]:
            f.write(' '.join('%.4f' % v for v in row) + '\n')
    if mode == 'relth':
        # lawine: a polygon around the same cells, thickness from Inputs/RELTH
        w = shapefile.Writer(f'{root}/Inputs/REL/rel', shapeType=shapefile.POLYGON)
        w.field('Name', 'C', 20); w.field('thickness', 'N', 10, 3)
        w.poly(P([(17.5, 47.5), (17.5, 152.5), (102.5, 152.5), (102.5, 47.5), (17.5, 47.5)])); w.record('box', 1.0)
        w.close()
