import numpy as np, os, shutil
os.makedirs('Inputs/RASTERS', exist_ok=True)
hdr = open('Inputs/dem.asc').read().split('\n')[:6]
nx, ny = int(hdr[0].split()[1]), int(hdr[1].split()[1]); csz = float(hdr[4].split()[1])
x = np.arange(nx) * csz; y = np.arange(ny) * csz
X, Y = np.meshgrid(x, y)  # row 0 = south
mu = np.where(X < 250.0, 0.2, 0.45)
xi = np.where(Y < 100.0, 2000.0, 500.0)
for name, a in (('fric_mu', mu), ('fric_xi', xi)):
    with open(f'Inputs/RASTERS/{name}.asc', 'w') as f:
        f.write('\n'.join(hdr) + '\n')
        for row in a[::-1]:  # north row first
            f.write(' '.join('%g' % v for v in row) + '\n')
inis = {
 'voellmy': 'frictModel = Voellmy\nmuvoellmy = 0.25\nxsivoellmy = 1500\n',
 'coulomb': 'frictModel = Coulomb\nmucoulomb = 0.4\n',
 'voellmyminshear': 'frictModel = VoellmyMinShear\nmuvoellmyminshear = 0.2\nxsivoellmyminshear = 1500\ntau0voellmyminshear = 300\n',
 'coulombminshear': 'frictModel = CoulombMinShear\nmucoulombminshear = 0.3\ntau0coulombminshear = 300\n',
 'samosatsmall': 'frictModel = samosATSmall\n',
 'samosatmedium': 'frictModel = samosATMedium\nmusamosatmedium = 0.2\ntau0samosatmedium = 100\nRs0samosatmedium = 0.3\nkappasamosatmedium = 0.4\nRsamosatmedium = 0.1\nBsamosatmedium = 3.5\n',
 'spatialvoellmy': 'frictModel = spatialVoellmy\n',
}
for k, v in inis.items():
    open(f'{k}.ini', 'w').write('[GENERAL]\nsimTypeList = null\ntEnd = 200\n' + v)
